"""Spatial relations between mapped objects from geometry: inside, on, near (as the simulator's truth)."""

from __future__ import annotations

import numpy as np

from ..classes import CLASS_NAMES, CONTAINERS, SUPPORTS

NEAR_DISTANCE = 1.0  # centre-to-centre horizontal distance, as toolkit.sim.world derives "near"
ON_TOLERANCE = 0.10  # metres between a subject's bottom and a support's top

_IS_CONTAINER = np.array([c in CONTAINERS for c in CLASS_NAMES], dtype=bool)
_IS_SUPPORT = np.array([c in SUPPORTS for c in CLASS_NAMES], dtype=bool)


def geometric_relations(mean: np.ndarray, extent: np.ndarray, classes: np.ndarray) -> list[tuple[int, str, int]]:
    """(subject index, relation, reference index) for objects at ``mean`` (N, 3) with ``extent`` (N, 3):
    "inside" or "on" pairs first (a container's test wins over a support's), row by row, then "near"
    for the pairs neither links. Vectorized over pairs (the mapping calls it every cycle per particle)."""
    n = len(mean)
    if n < 2:
        return []
    mean = np.asarray(mean, dtype=float)
    extent = np.asarray(extent, dtype=float)
    cls = np.asarray(classes, dtype=int)
    d = mean[:, None, :2] - mean[None, :, :2]
    within = np.all(np.abs(d) <= extent[None, :, :2] / 2 + 0.02, axis=2)  # a's centre over b's footprint
    np.fill_diagonal(within, False)
    top = mean[:, 2] + extent[:, 2] / 2  # of the reference b (columns)
    bottom = mean[:, 2] - extent[:, 2] / 2  # of the subject a (rows)
    inside = (within & _IS_CONTAINER[cls][None, :] & (mean[:, 2][:, None] < top[None, :])
              & (extent[:, 2][:, None] < extent[:, 2][None, :]))
    on = within & ~inside & _IS_SUPPORT[cls][None, :] & (np.abs(bottom[:, None] - top[None, :]) < ON_TOLERANCE)
    linked = inside | on
    out: list[tuple[int, str, int]] = [(int(a), "inside" if inside[a, b] else "on", int(b))
                                       for a, b in zip(*np.nonzero(linked))]
    dist = np.hypot(d[..., 0], d[..., 1])
    near = (dist < NEAR_DISTANCE) & ~linked & ~linked.T
    np.fill_diagonal(near, False)
    out += [(int(a), "near", int(b)) for a, b in zip(*np.nonzero(near))]
    return out
