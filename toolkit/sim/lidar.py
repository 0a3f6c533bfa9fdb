"""The Husky's 2D lidar: a Hokuyo UTM-30LX (270 degrees, 0.25 degree steps, 0.1 to 30 m), ray cast
against the same scene the camera sees (walls, obstacles and every object at the scan height)."""

from __future__ import annotations

import math

import numpy as np

from ..messages import LaserScan
from ..transforms import Transform, quat_to_matrix
from .camera import laser_in_base
from .render import SceneModel
from .world import WorldSpec

FOV = math.radians(270.0)
INCREMENT = math.radians(0.25)
BEAMS = 1081
ANGLE_MIN = -FOV / 2
RANGE_MIN = 0.1
RANGE_MAX = 30.0


def range_sigma(r: np.ndarray) -> np.ndarray:
    """UTM-30LX accuracy: about 10 mm up to 10 m, 30 mm beyond."""
    return np.where(r < 10.0, 0.01, 0.03).astype(np.float32)


class Lidar:
    def __init__(self, world: WorldSpec, seed: int = 0, noise: bool = True, *, model: SceneModel | None = None) -> None:
        self.world = world
        self.noise = noise
        self.rng = np.random.default_rng(seed)
        self.model = model if model is not None else SceneModel(world)
        a = ANGLE_MIN + INCREMENT * np.arange(BEAMS)
        self._dirs = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], 1)
        self._cos, self._sin = np.cos(a), np.sin(a)
        self.sensor_pose = laser_in_base()
        self._rays = np.empty((BEAMS, 6), np.float32)

    def use_model(self, model: SceneModel) -> None:
        """Cast into ``model``'s scene from now on (the world changed: an object was taken)."""
        self.model = model
        self.world = model.world

    def scan(self, base_pose: Transform, stamp_ns: int) -> LaserScan:
        """One sweep from the robot at ``base_pose`` (map <- base_link), ranges in the laser frame."""
        pose = base_pose @ self.sensor_pose
        rot = quat_to_matrix(pose.rotation)
        rays = self._rays  # the cast copies nothing back into it, so one buffer serves every scan
        for j in range(3):
            # beam directions lie in the laser's x-y plane: the third column of ``rot`` never contributes;
            # element-wise rather than a BLAS matmul, whose threads cost more than the product
            rays[:, j] = pose.translation[j]
            rays[:, 3 + j] = self._cos * rot[j, 0] + self._sin * rot[j, 1]
        t = self.model.cast_t(rays)
        if self.noise:
            noise = self.rng.standard_normal(BEAMS, dtype=np.float32)
            t = t + noise * range_sigma(np.where(np.isfinite(t), t, 0.0))
        ranges = np.where((t >= RANGE_MIN) & (t <= RANGE_MAX), t, np.float32(np.inf)).astype(np.float32)
        return LaserScan(int(stamp_ns), ANGLE_MIN, INCREMENT, RANGE_MIN, RANGE_MAX, ranges, self.sensor_pose)
