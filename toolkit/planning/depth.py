"""Obstacles seen by the camera: the depth image as points in the map, split into floor and obstacle.

Navigation stacks build costmaps from depth points the same way (a voxel or obstacle layer beside the
laser's): every depth pixel (subsampled) is carried into the map frame; points between
``MIN_HEIGHT_M`` and ``MAX_HEIGHT_M`` above the floor are obstacles the robot would hit (cans, books,
box walls below the lidar's plane at 0.30 m), points on the floor clear their cell. It needs no
detector, so AP and EP see the same obstacles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..messages import CameraIntrinsics
from ..transforms import Transform

MIN_HEIGHT_M = 0.025  # a 4 cm book stops the Husky; the floor's height noise at 3 m is about 1 cm
FLOOR_HEIGHT_M = 0.012  # below this a point is floor: free space
MAX_HEIGHT_M = 1.3  # the Husky with the folded UR5 is lower than this
MAX_RANGE_M = 3.0  # depth beyond this is too noisy to mark small things (sigma 1.9 cm at 3 m)
STRIDE = 4  # every 4th pixel in each direction: 80 x 60 points at 320 x 240


@dataclass(frozen=True)
class DepthPoints:
    obstacles: np.ndarray  # (N, 2) map x, y of obstacle points
    floor: np.ndarray  # (M, 2) map x, y of floor points


def depth_points(depth: np.ndarray, intrinsics: CameraIntrinsics, camera_pose: Transform, *,
                 stride: int = STRIDE, max_range_m: float = MAX_RANGE_M) -> DepthPoints:
    """Obstacle and floor points of one depth image (metres along the optical axis, 0 = no return)
    taken from ``camera_pose`` (map <- camera optical frame)."""
    h, w = depth.shape
    sx = intrinsics.width / w  # intrinsics may be of a different resolution than the depth image
    sy = intrinsics.height / h
    d = depth[::stride, ::stride].astype(np.float64)
    vv, uu = np.mgrid[0:h:stride, 0:w:stride]
    ok = (d > 0.0) & (d <= max_range_m)
    z = d[ok]
    x = ((uu[ok] + 0.5) * sx - intrinsics.cx) / intrinsics.fx * z
    y = ((vv[ok] + 0.5) * sy - intrinsics.cy) / intrinsics.fy * z
    pts = camera_pose.apply(np.stack([x, y, z], axis=1)) if z.size else np.zeros((0, 3))
    height = pts[:, 2]
    obstacle = (height >= MIN_HEIGHT_M) & (height <= MAX_HEIGHT_M)
    return DepthPoints(pts[obstacle, :2], pts[height < FLOOR_HEIGHT_M, :2])
