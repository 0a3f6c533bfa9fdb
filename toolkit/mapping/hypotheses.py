"""Annotations from language -> hypothesized objects, sampled per particle.

For ``relation(subject, reference)`` (e.g. inside(ball, box)) a particle with no pair satisfying it
chooses a reference: an existing seen one of that class, in proportion to the chance an object in its
slot would have escaped detection so far (a box already looked into is unlikely), or a *new* one, with
weight ``new_reference_weight`` times the unexplored fraction of the bounds, placed uniformly over
unexplored cells (the prior over unexplored free space). The subject is hypothesized in the slot.
``exists(c)`` with no object of class c places one in unexplored space. Particles sample
independently, so together they hold the distribution.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from ..classes import BY_NAME, CLASS_NAMES, CONTAINERS, SUPPORTS
from ..messages import Annotation, AnnotationKind
from .config import MapConfig
from .keys import Parent
from .particle import Particle, Predicted, slot_position
from .relations import geometric_relations
from .visibility import ExploredGrid

SIDE_OFFSET = 0.6  # metres between a subject and its reference for near / left_of / ...


def seen_relations(layer) -> list[tuple[int, str, int]]:
    cache = getattr(layer, "_rel_cache", None)
    if cache is None or cache[0] != layer.version:
        kept = layer.kept()
        rels = [r for r in geometric_relations(layer.mean, layer.sizes(), layer.classes()) if kept[r[0]] and kept[r[2]]]
        layer._rel_cache = cache = (layer.version, rels)
    return cache[1]


def satisfied(p: Particle, ann: Annotation) -> bool:
    lay = p.layer
    classes = lay.classes()
    real = lay.kept()  # an uncertain landmark stands for its annotation like a hypothesis does
    s = CLASS_NAMES.index(ann.subject)
    if ann.kind == AnnotationKind.EXISTS:
        return bool(np.any((classes == s) & real)) or any(q.cls == s for q in p.predicted)
    r = CLASS_NAMES.index(ann.reference)
    for q in p.predicted:
        if q.cls == s and q.relation == ann.relation and q.parent is not None:
            if q.parent[0] == Parent.LANDMARK and classes[q.parent[1]] == r and real[q.parent[1]]:
                return True
            if q.parent[0] == Parent.PREDICTED:
                par = p.find(q.parent[1])
                if par is not None and par.cls == r:
                    return True
    return any(rel == ann.relation and classes[a] == s and classes[b] == r for a, rel, b in seen_relations(lay))


def satisfied_by_seen(layer, ann: Annotation) -> bool:
    cache = getattr(layer, "_sat_cache", None)
    if cache is None or cache[0] != layer.version:
        fresh: dict[str, bool] = {}
        layer._sat_cache = cache = (layer.version, fresh)
    key = str(ann)
    if key not in cache[1]:
        cache[1][key] = _satisfied_by_seen(layer, ann)
    return cache[1][key]


def _satisfied_by_seen(layer, ann: Annotation) -> bool:
    classes = layer.classes()
    real = layer.existing()  # believed objects only: an uncertain one does not end the search
    s = CLASS_NAMES.index(ann.subject)
    if ann.kind == AnnotationKind.EXISTS:
        return bool(np.any((classes == s) & real))
    r = CLASS_NAMES.index(ann.reference)
    return any(rel == ann.relation and classes[a] == s and classes[b] == r and real[a] and real[b]
               for a, rel, b in seen_relations(layer))


def prune(p: Particle, annotations) -> int:
    """Drop hypotheses made for an annotation that seen objects now satisfy ("the ball" was found)."""
    done = {str(a) for a in annotations if satisfied_by_seen(p.layer, a)}
    drop = [q.id for q in p.predicted if q.annotation in done]
    for pid in drop:
        p.remove(pid)
    return len(drop)


def ensure(p: Particle, annotations, grid: ExploredGrid, cfg: MapConfig,
           rng: np.random.Generator | Callable[[], np.random.Generator], robot_yaw: float | Callable[[], float]) -> int:
    """Sample hypotheses for the annotations this particle does not satisfy; return how many. ``rng`` and
    ``robot_yaw`` may be given as functions, called once, when the first hypothesis is sampled."""
    made = 0
    ordered = [a for a in annotations if a.kind != AnnotationKind.EXISTS] + [a for a in annotations if a.kind == AnnotationKind.EXISTS]
    got: tuple[np.random.Generator, float] | None = None
    for ann in ordered:
        if not satisfied(p, ann):
            if got is None:
                got = (rng() if callable(rng) else rng, robot_yaw() if callable(robot_yaw) else robot_yaw)
            _sample(p, ann, grid, cfg, got[0], got[1])
            made += 1
    return made


def _free_position(p: Particle, grid: ExploredGrid, rng, cls: int, cfg: MapConfig) -> Predicted:
    avoid = p.layer.mean[:, :2] if p.layer.size else None
    size = BY_NAME[CLASS_NAMES[cls]].size
    xy = grid.sample_unexplored(rng, avoid, footprint=min(size[:2]) / 2)
    mean = np.array([xy[0], xy[1], size[2] / 2])
    cov = np.diag([cfg.hypothesis_sigma_xy**2, cfg.hypothesis_sigma_xy**2, cfg.hypothesis_sigma_z**2])
    return Predicted(p.new_id(), cls, mean, cov)


def _sample(p: Particle, ann: Annotation, grid: ExploredGrid, cfg: MapConfig, rng, robot_yaw: float) -> None:
    s = CLASS_NAMES.index(ann.subject)
    if ann.kind == AnnotationKind.EXISTS:
        q = _free_position(p, grid, rng, s, cfg)
        q.annotation = str(ann)
        p.predicted.append(q)
        return
    r = CLASS_NAMES.index(ann.reference)
    rel = ann.relation
    lay = p.layer
    slot_rel = rel in ("inside", "on")
    cands: list[tuple] = []
    weights: list[float] = []
    classes = lay.classes()
    for j in np.nonzero((classes == r) & lay.kept())[0]:
        cands.append((Parent.LANDMARK, int(j)))
        weights.append(math.exp(lay.slot_logmiss[j, s]) if slot_rel else 1.0)
    for q in p.predicted:
        if q.cls == r:
            cands.append((Parent.PREDICTED, q.id))
            weights.append(1.0)
    cands.append(("new",))
    weights.append(cfg.new_reference_weight * max(grid.unexplored_fraction(), 1e-3))
    w = np.asarray(weights)
    choice = cands[int(rng.choice(len(cands), p=w / w.sum()))]
    if choice[0] == "new":
        ref = _free_position(p, grid, rng, r, cfg)
        ref.annotation = str(ann)
        p.predicted.append(ref)
        parent = (Parent.PREDICTED, ref.id)
        pm, pe, pc = ref.mean, np.asarray(ref.size), ref.cov
    else:
        parent = choice
        if choice[0] == Parent.LANDMARK:
            j = choice[1]
            pm, pe, pc = lay.mean[j], lay.sizes()[j], lay.cov[j]
        else:
            found = p.find(choice[1])
            assert found is not None  # candidates are this particle's own hypotheses
            pm, pe, pc = found.mean, np.asarray(found.size), found.cov
    offset = np.zeros(3)
    if not slot_rel:
        ang = {"left_of": math.pi / 2, "right_of": -math.pi / 2, "in_front_of": math.pi, "behind": 0.0}.get(rel or "")
        ang = robot_yaw + ang if ang is not None else rng.uniform(-math.pi, math.pi)
        offset[:2] = SIDE_OFFSET * np.array([math.cos(ang), math.sin(ang)])
    size = BY_NAME[ann.subject].size
    mean = slot_position(pm, pe, rel, size, offset)
    cov = pc + np.diag([cfg.slot_sigma_xy**2, cfg.slot_sigma_xy**2, 0.05**2])
    q = Predicted(p.new_id(), s, mean, cov, parent, rel, offset, 0.0, str(ann))
    if slot_rel and cfg.view_sectors and parent[0] == Parent.LANDMARK:
        q.sector_miss = lay.slot_sector[int(parent[1]), s].copy()  # bearings the slot was already missed from stay spent
    p.predicted.append(q)


def check_annotation(ann: Annotation) -> str | None:
    """Why an annotation cannot be mapped, or None."""
    if ann.subject not in CLASS_NAMES:
        return f"unknown class {ann.subject!r} in {ann}"
    if ann.kind == AnnotationKind.EXISTS:
        return None
    if ann.reference not in CLASS_NAMES:
        return f"unknown class {ann.reference!r} in {ann}"
    if ann.relation == "inside" and ann.reference not in CONTAINERS:
        return f"{ann}: a {ann.reference} is not a container"
    if ann.relation == "on" and ann.reference not in SUPPORTS:
        return f"{ann}: a {ann.reference} is not a support"
    return None
