"""Rigid transforms, the one module every stage uses (REP 103: x forward, y left, z up).

Poses are position (x, y, z) plus quaternion (x, y, z, w), as in ROS. ``Transform`` is a frozen
value; compose with ``@``. Homogeneous 4x4 matrices are float64.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt


def quat_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0))


def quat_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def quat_to_matrix(q) -> np.ndarray:
    x, y, z, w = (float(v) for v in q)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n == 0.0:
        raise ValueError("zero quaternion")
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(r: np.ndarray) -> tuple[float, float, float, float]:
    r = np.asarray(r, dtype=float)
    t = r[0, 0] + r[1, 1] + r[2, 2]
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        w, x, y, z = 0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        w, x, y, z = (r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        w, x, y, z = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        w, x, y, z = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s
    if w < 0:  # canonical sign
        x, y, z, w = -x, -y, -z, -w
    return (float(x), float(y), float(z), float(w))


def yaw_of_quat(q) -> float:
    x, y, z, w = (float(v) for v in q)
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def slerp(q0, q1, t: float) -> tuple[float, float, float, float]:
    a = np.asarray(q0, dtype=float)
    b = np.asarray(q1, dtype=float)
    d = float(np.dot(a, b))
    if d < 0:
        b, d = -b, -d
    if d > 0.9995:
        q = a + t * (b - a)
    else:
        th = math.acos(d)
        q = (math.sin((1 - t) * th) * a + math.sin(t * th) * b) / math.sin(th)
    q = q / np.linalg.norm(q)
    return tuple(float(v) for v in q)  # type: ignore[return-value]


@dataclass(frozen=True)
class Transform:
    """A rigid transform ``parent <- child``: maps points in the child frame into the parent frame."""

    translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)  # x, y, z, w

    @staticmethod
    def identity() -> "Transform":
        return Transform()

    @staticmethod
    def from_matrix(m: np.ndarray) -> "Transform":
        m = np.asarray(m, dtype=float)
        return Transform(tuple(float(v) for v in m[:3, 3]), matrix_to_quat(m[:3, :3]))  # type: ignore[arg-type]

    @staticmethod
    def from_xy_yaw(x: float, y: float, yaw: float, z: float = 0.0) -> "Transform":
        return Transform((float(x), float(y), float(z)), quat_from_yaw(yaw))

    @staticmethod
    def from_pose7(p) -> "Transform":
        """From a flat (x, y, z, qx, qy, qz, qw) sequence, the layout datasets store."""
        return Transform((float(p[0]), float(p[1]), float(p[2])), (float(p[3]), float(p[4]), float(p[5]), float(p[6])))

    def as_pose7(self) -> list[float]:
        return [*self.translation, *self.rotation]

    def matrix(self) -> np.ndarray:
        m = np.eye(4)
        m[:3, :3] = quat_to_matrix(self.rotation)
        m[:3, 3] = self.translation
        return m

    def inverse(self) -> "Transform":
        r = quat_to_matrix(self.rotation)
        t = -r.T @ np.asarray(self.translation)
        return Transform(tuple(float(v) for v in t), matrix_to_quat(r.T))  # type: ignore[arg-type]

    def __matmul__(self, other: "Transform") -> "Transform":
        return Transform.from_matrix(self.matrix() @ other.matrix())

    def apply(self, points: npt.ArrayLike) -> np.ndarray:
        """Transform an (N, 3) or (3,) array of points from the child frame to the parent frame."""
        p = np.asarray(points, dtype=float)
        r = quat_to_matrix(self.rotation)
        return p @ r.T + np.asarray(self.translation)

    @property
    def yaw(self) -> float:
        return yaw_of_quat(self.rotation)

    def interpolate(self, other: "Transform", t: float) -> "Transform":
        a = np.asarray(self.translation)
        b = np.asarray(other.translation)
        return Transform(tuple(float(v) for v in a + t * (b - a)), slerp(self.rotation, other.rotation, t))  # type: ignore[arg-type]
