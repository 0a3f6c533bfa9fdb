"""A particle: a shared metric layer (seen objects) plus its own language hypotheses and weight."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..classes import BY_NAME, CLASS_NAMES
from .keys import Parent
from .metric import MetricLayer

CONTAINER_FLOOR = 0.02  # wall/floor thickness of open containers, as the simulator builds them


@dataclass
class Predicted:
    """A hypothesized object: placed by language, not yet seen (``is_predicted``)."""

    id: str
    cls: int
    mean: np.ndarray  # (3,) map frame
    cov: np.ndarray  # (3, 3)
    parent: tuple | None = None  # (Parent.LANDMARK, landmark index) or (Parent.PREDICTED, predicted id)
    relation: str | None = None  # inside, on, near, ... to its parent
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))  # xy offset from the parent
    logmiss: float = 0.0  # accumulated log P(escaped detection) from negative evidence
    annotation: str = ""
    spread: np.ndarray | None = None  # (2,) xy extent of the parent's slot it may be anywhere in
    sector_miss: np.ndarray | None = None  # in a seen container's slot: its misses per bearing (mapping/sectors.py)

    @property
    def class_name(self) -> str:
        return CLASS_NAMES[self.cls]

    @property
    def size(self) -> tuple[float, float, float]:
        return BY_NAME[self.class_name].size

    def copy(self) -> "Predicted":
        return Predicted(self.id, self.cls, self.mean.copy(), self.cov.copy(), self.parent, self.relation, self.offset.copy(),
                         self.logmiss, self.annotation, None if self.spread is None else self.spread.copy(),
                         None if self.sector_miss is None else self.sector_miss.copy())


class Particle:
    __slots__ = ("layer", "predicted", "log_w", "next_id")

    def __init__(self, layer: MetricLayer) -> None:
        self.layer = layer
        self.predicted: list[Predicted] = []
        self.log_w = 0.0
        self.next_id = 0

    def copy(self) -> "Particle":
        p = Particle(self.layer)  # the layer is shared; it is copied when the two diverge
        p.predicted = [q.copy() for q in self.predicted]
        p.log_w = self.log_w
        p.next_id = self.next_id
        return p

    def new_id(self) -> str:
        self.next_id += 1
        return f"hyp{self.next_id}"

    def find(self, pid: str) -> Predicted | None:
        for q in self.predicted:
            if q.id == pid:
                return q
        return None

    def remove(self, pid: str) -> None:
        """Drop a hypothesis and every hypothesis placed relative to it."""
        drop = {pid}
        changed = True
        while changed:
            changed = False
            for q in self.predicted:
                if q.id not in drop and q.parent and q.parent[0] == Parent.PREDICTED and q.parent[1] in drop:
                    drop.add(q.id)
                    changed = True
        self.predicted = [q for q in self.predicted if q.id not in drop]

    def follow_parents(self, slot_sigma: float) -> None:
        """Hypotheses inside/on an object move with it (the relation edge holds them there)."""
        lay = self.layer
        for _ in range(3):  # chains are short: ball in box in ...
            for q in self.predicted:
                if q.parent is None:
                    continue
                if q.parent[0] == Parent.LANDMARK:
                    j = q.parent[1]
                    pm, pc, pe = lay.mean[j], lay.cov[j], lay.sizes()[j]
                else:
                    par = self.find(q.parent[1])
                    if par is None:
                        continue
                    pm, pc, pe = par.mean, par.cov, np.asarray(par.size)
                q.mean = slot_position(pm, pe, q.relation, q.size, q.offset)
                q.spread = np.asarray(pe[:2], dtype=float) if q.relation in ("inside", "on") else None
                q.cov = pc.copy() + np.diag([slot_sigma**2, slot_sigma**2, 0.05**2])


def slot_position(parent_mean, parent_extent, relation, size, offset) -> np.ndarray:
    """Where an object of ``size`` sits ``relation`` its parent (centre, map frame)."""
    p = np.array(parent_mean, dtype=float)
    p[:2] += offset[:2]
    if relation == "inside":
        p[2] = parent_mean[2] - parent_extent[2] / 2 + CONTAINER_FLOOR + size[2] / 2
    elif relation == "on":
        p[2] = parent_mean[2] + parent_extent[2] / 2 + size[2] / 2
    else:
        p[2] = size[2] / 2
    return p


# Points spread over a slot (a container's floor, a support's top): the visibility of an object
# somewhere in the slot is their mean visibility, not that of the centre alone.
SLOT_PATTERN = np.array([[0.0, 0.0], [0.25, 0.25], [-0.25, 0.25], [0.25, -0.25], [-0.25, -0.25]])


def slot_points(centres: np.ndarray, spreads: np.ndarray) -> np.ndarray:
    """(N, 5, 3) points over each slot: ``centres`` (N, 3), ``spreads`` (N, 2) xy extents."""
    pts = np.repeat(centres[:, None, :], len(SLOT_PATTERN), axis=1)
    pts[:, :, :2] += SLOT_PATTERN[None] * spreads[:, None, :]
    return pts
