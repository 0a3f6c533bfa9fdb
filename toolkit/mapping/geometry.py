"""Planar pose helpers (x, y, theta) as small numpy arrays, and the pose-to-point measurement model."""

from __future__ import annotations

import math

import numpy as np

from ..transforms import Transform


def pose2_of(t: Transform) -> np.ndarray:
    """(x, y, yaw) of a transform; the Husky drives on a flat floor, so this is all odometry knows."""
    return np.array([t.translation[0], t.translation[1], t.yaw])


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    c, s = math.cos(a[2]), math.sin(a[2])
    th = a[2] + b[2]
    return np.array([a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], math.atan2(math.sin(th), math.cos(th))])


def inverse(a: np.ndarray) -> np.ndarray:
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([-c * a[0] - s * a[1], s * a[0] - c * a[1], -a[2]])


def between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a^-1 * b: the motion from a to b expressed in a."""
    return compose(inverse(a), b)


def rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def apply_points(a: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Apply planar pose ``a`` to (N, 3) points (x, y rotated and shifted; z unchanged)."""
    out = np.array(pts, dtype=float, copy=True)
    r = rot(a[2])
    out[:, :2] = pts[:, :2] @ r.T + a[:2]
    return out


def rotate_covs(theta: float, covs: np.ndarray) -> np.ndarray:
    """Rotate the xy block of (N, 3, 3) covariances by ``theta`` about z."""
    r3 = np.eye(3)
    r3[:2, :2] = rot(theta)
    return r3 @ covs @ r3.T


def bearing_range(p: np.ndarray, cov_xy: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Bearing, range and their 2x2 covariance for a point ``p`` (x, y) in the robot frame."""
    x, y = float(p[0]), float(p[1])
    r2 = max(x * x + y * y, 1e-6)
    r = math.sqrt(r2)
    j = np.array([[-y / r2, x / r2], [x / r, y / r]])
    cov = j @ cov_xy @ j.T
    return math.atan2(y, x), r, cov + np.eye(2) * 1e-9
