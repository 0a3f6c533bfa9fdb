"""Adaptive selection: the cheapest set of bank detectors that covers the classes an instruction needs.

Weighted set cover, solved exactly by branch and bound (banks are small: tens of detectors). Branch on
the uncovered class with the fewest covering detectors, try its detectors cheapest first, prune any
partial cover already as costly as the best. Ties break towards fewer detectors, then bank order, so
the answer is deterministic. Classes no detector covers are reported as ``uncovered``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Protocol, Sequence

from ..errors import PerceptionError


class _HasDetector(Protocol):
    name: str
    classes: tuple[str, ...]
    cost_s: float


@dataclass(frozen=True)
class Selection:
    detectors: tuple[str, ...]  # in bank order
    covered: frozenset[str]
    uncovered: frozenset[str]
    cost_s: float


# A detector whose measured recall of a class (DetectorBank.detection_probability) is below this does not
# cover it: the general detector lists the mug and the apple but finds 16 % and 8 % of them, so the cheapest
# cover of "the mug on the table" was the general detector alone.
MIN_COVER_RECALL = 0.5


@dataclass(frozen=True)
class _Covers:
    name: str
    classes: tuple[str, ...]
    cost_s: float


def select_detectors(bank, classes: Iterable[str], min_recall: float = MIN_COVER_RECALL) -> Selection:
    """Cheapest cover of ``classes`` by ``bank.detectors`` (each with name, classes, cost_s), where a
    detector covers a class it lists only if its measured recall of it is unknown or at least
    ``min_recall``; a class that no detector covers that well is covered by any detector listing it."""
    need = frozenset(classes)
    dets = list(bank.detectors)
    recall = {d.name: bank.detection_probability([d.name]) for d in dets}
    strong = {d.name: tuple(c for c in d.classes if recall[d.name].get(c, 1.0) >= min_recall) for d in dets}
    well = {c for cs in strong.values() for c in cs}
    return cover([_Covers(d.name, tuple(c for c in d.classes if c in strong[d.name] or c not in well), d.cost_s)
                  for d in dets], need)


def cover(detectors: Sequence[_HasDetector], classes: Iterable[str], max_nodes: int = 200_000) -> Selection:
    need = frozenset(classes)
    dets = list(detectors)
    coverable = frozenset(c for d in dets for c in d.classes)
    target = need & coverable
    uncovered = need - coverable
    if not target:
        return Selection((), frozenset(), uncovered, 0.0)
    order = {d.name: i for i, d in enumerate(dets)}
    useful = [d for d in dets if target & set(d.classes)]
    by_class = {c: sorted((d for d in useful if c in d.classes), key=lambda d: (d.cost_s, order[d.name])) for c in target}

    best: list = [None]  # (cost, n, index tuple), chosen names
    nodes = [0]

    def key(cost: float, chosen: list) -> tuple:
        return (round(cost, 12), len(chosen), tuple(sorted(order[d.name] for d in chosen)))

    def search(left: frozenset, chosen: list, cost: float) -> None:
        nodes[0] += 1
        if nodes[0] > max_nodes:
            raise PerceptionError(f"detector selection: the bank is too large for exact cover ({len(useful)} detectors)")
        if best[0] is not None and round(cost, 12) > best[0][0][0]:
            return
        if not left:
            k = key(cost, chosen)
            if best[0] is None or k < best[0][0]:
                best[0] = (k, list(chosen))
            return
        c = min(left, key=lambda x: (len(by_class[x]), x))
        for d in by_class[c]:
            if d in chosen:
                continue
            chosen.append(d)
            search(left - set(d.classes), chosen, cost + d.cost_s)
            chosen.pop()

    search(target, [], 0.0)
    chosen = sorted(best[0][1], key=lambda d: order[d.name])
    return Selection(
        tuple(d.name for d in chosen),
        frozenset(c for d in chosen for c in d.classes) & need,
        uncovered,
        float(sum(d.cost_s for d in chosen)),
    )
