"""Spatial relations between mapped objects from geometry: inside, on, near (as the simulator's truth)."""

from __future__ import annotations

import numpy as np

from ..classes import CLASS_NAMES, CONTAINERS, SUPPORTS

NEAR_DISTANCE = 1.0  # centre-to-centre horizontal distance, as toolkit.sim.world derives "near"
ON_TOLERANCE = 0.10  # metres between a subject's bottom and a support's top


def geometric_relations(mean: np.ndarray, extent: np.ndarray, classes: np.ndarray) -> list[tuple[int, str, int]]:
    """(subject index, relation, reference index) for objects at ``mean`` (N, 3) with ``extent`` (N, 3)."""
    n = len(mean)
    out: list[tuple[int, str, int]] = []
    if n < 2:
        return out
    names = [CLASS_NAMES[c] for c in classes]
    d = mean[:, None, :2] - mean[None, :, :2]
    within = np.all(np.abs(d) <= extent[None, :, :2] / 2 + 0.02, axis=2)  # a's centre over b's footprint
    linked: set[tuple[int, int]] = set()
    for a in range(n):
        for b in range(n):
            if a == b or not within[a, b]:
                continue
            top_b = mean[b, 2] + extent[b, 2] / 2
            bottom_a = mean[a, 2] - extent[a, 2] / 2
            if names[b] in CONTAINERS and mean[a, 2] < top_b and extent[a, 2] < extent[b, 2]:
                out.append((a, "inside", b))
                linked.add((a, b))
            elif names[b] in SUPPORTS and abs(bottom_a - top_b) < ON_TOLERANCE:
                out.append((a, "on", b))
                linked.add((a, b))
    dist = np.hypot(d[..., 0], d[..., 1])
    for a in range(n):
        for b in range(n):
            if a != b and dist[a, b] < NEAR_DISTANCE and (a, b) not in linked and (b, a) not in linked:
                out.append((a, "near", b))
    return out
