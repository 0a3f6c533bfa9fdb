"""Spatial relations between the objects of a world hypothesis, as boolean matrices (vectorized).

``relation_matrices(world)[rel][i, j]`` is True when object i stands in ``rel`` to object j. ``inside``
and ``on`` come from the world's relation edges, or from geometry where an edge is missing (a particle
may place a hypothesized object without one). Directional relations (left_of, right_of, in_front_of,
behind) are read from the robot's point of view, as a person standing behind the robot would say them.
"""

from __future__ import annotations

import math

import numpy as np

from ..classes import CONTAINERS, RELATIONS, SUPPORTS
from ..messages import WorldHypothesis

NEAR_M = 1.5  # a little wider than the simulator's ground-truth "near" (1.0 m): how people use it
SIDE_MIN_M = 0.3  # the offset that makes "left of" or "behind" unambiguous
SIDE_REACH_M = 2.5  # beyond this, no directional relation is said
ALONG_MAX_M = 1.5  # for left/right: how far apart along the viewing axis at most
LATERAL_MAX_M = 1.0  # for in front of/behind: how far apart sideways at most


def robot_frame_xy(world: WorldHypothesis, pos: np.ndarray) -> np.ndarray:
    """Object centres (N, 3) -> (N, 2) in the robot frame (x forward, y left)."""
    t = world.robot_pose
    qx, qy, qz, qw = t.rotation
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    c, s = math.cos(yaw), math.sin(yaw)
    dx = pos[:, 0] - t.translation[0]
    dy = pos[:, 1] - t.translation[1]
    out = np.empty((len(pos), 2))
    out[:, 0] = c * dx + s * dy
    out[:, 1] = -s * dx + c * dy
    return out


def relation_matrices(world: WorldHypothesis) -> dict[str, np.ndarray]:
    objs = world.objects
    n = len(objs)
    pos = np.array([o.position for o in objs], dtype=float).reshape(n, 3)
    size = np.array([o.size for o in objs], dtype=float).reshape(n, 3)
    cls = [o.class_name for o in objs]
    index = {o.id: i for i, o in enumerate(objs)}
    out: dict[str, np.ndarray] = {}
    eye = np.eye(n, dtype=bool)

    dxy = pos[:, None, :2] - pos[None, :, :2]
    dist = np.hypot(dxy[..., 0], dxy[..., 1])
    within = (np.abs(dxy) <= size[None, :, :2] / 2 + 1e-6).all(axis=2)
    is_cont = np.array([c in CONTAINERS for c in cls])
    is_supp = np.array([c in SUPPORTS for c in cls])
    bottom = pos[:, 2] - size[:, 2] / 2
    top = pos[:, 2] + size[:, 2] / 2
    inside = within & is_cont[None, :] & (bottom[:, None] >= bottom[None, :] - 0.05) & (pos[:, 2][:, None] < top[None, :])
    on = within & is_supp[None, :] & (np.abs(bottom[:, None] - top[None, :]) < 0.06)
    on &= ~inside
    for r in world.relations:
        i, j = index.get(r.subject), index.get(r.reference)
        if i is None or j is None:
            continue
        if r.relation == "inside":
            inside[i, j] = True
        elif r.relation == "on":
            on[i, j] = True
    out["inside"] = inside & ~eye
    out["on"] = on & ~eye
    linked = out["inside"] | out["on"] | out["inside"].T | out["on"].T
    out["near"] = (dist < NEAR_M) & ~eye & ~linked

    rf = robot_frame_xy(world, pos)
    ax = rf[:, None, 0] - rf[None, :, 0]  # + : i is farther from the robot than j
    ay = rf[:, None, 1] - rf[None, :, 1]  # + : i is left of j
    close = (dist < SIDE_REACH_M) & ~eye & ~linked
    out["left_of"] = close & (ay > SIDE_MIN_M) & (np.abs(ax) < ALONG_MAX_M)
    out["right_of"] = close & (ay < -SIDE_MIN_M) & (np.abs(ax) < ALONG_MAX_M)
    out["in_front_of"] = close & (ax < -SIDE_MIN_M) & (np.abs(ay) < LATERAL_MAX_M)
    out["behind"] = close & (ax > SIDE_MIN_M) & (np.abs(ay) < LATERAL_MAX_M)
    assert set(out) == set(RELATIONS)
    return out


def robot_distances(world: WorldHypothesis) -> np.ndarray:
    pos = np.array([o.position for o in world.objects], dtype=float).reshape(-1, 3)
    return np.hypot(*(pos[:, :2] - np.asarray(world.robot_pose.translation[:2])).T)
