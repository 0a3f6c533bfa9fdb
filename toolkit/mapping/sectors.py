"""Miss evidence that saturates per viewing bearing.

A detector that misses an object from one side tends to miss it again from that side (the same
occluding wall, the same unlucky appearance), so the frames of one viewpoint are not independent
looks. Slot misses (would an object inside a container have been seen?) are therefore summed per
bearing sector around the container, and each sector's sum is floored at the evidence of
``MapConfig.sector_looks`` confident looks: a box missed from the west for ten frames is worth about
one look, and a view from the south still counts in full.
"""

from __future__ import annotations

import math

import numpy as np


def sector_of(cam_xy, pts_xy: np.ndarray, sectors: int) -> np.ndarray:
    """The bearing sector (0..sectors-1) of the camera around each (N, 2) point."""
    pts_xy = np.asarray(pts_xy, dtype=float).reshape(-1, 2)
    ang = np.arctan2(cam_xy[1] - pts_xy[:, 1], cam_xy[0] - pts_xy[:, 0])
    return (np.floor((ang + math.pi) / (2 * math.pi / sectors)).astype(np.int64)) % sectors


def capped_add(state: np.ndarray, upd: np.ndarray, cap: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(new state, the change actually added) for log-miss ``upd`` (<= 0) added to ``state`` floored at ``cap``."""
    new = np.maximum(state + upd, np.minimum(state, cap))
    return new, new - state
