"""A 2D occupancy grid of a world for the generator's solvability check and route planning.

Cells are ``resolution`` metres; a cell is blocked when the robot's disc (``robot_radius``) centred
there would touch an obstacle or a floor object's footprint. Paths are 8-connected breadth-first
searches, shortened by line-of-sight ("string pulling") into a few waypoints.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from .world import WorldSpec

ROBOT_RADIUS = 0.6  # Husky A200: 0.99 x 0.67 m; its half-diagonal, the clearance to turn in place


class Grid:
    def __init__(self, world: WorldSpec, *, resolution: float = 0.1, robot_radius: float = ROBOT_RADIUS,
                 ignore: frozenset[str] = frozenset()) -> None:
        self.world = world
        self.res = resolution
        xmin, ymin, xmax, ymax = world.bounds
        self.origin = (xmin, ymin)
        self.nx = int(math.ceil((xmax - xmin) / resolution))
        self.ny = int(math.ceil((ymax - ymin) / resolution))
        xs = xmin + (np.arange(self.nx) + 0.5) * resolution
        ys = ymin + (np.arange(self.ny) + 0.5) * resolution
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        pts = np.stack([gx.ravel(), gy.ravel()], 1)
        blocked = np.zeros(len(pts), bool)
        rects = [(o.x, o.y, o.yaw, o.size[0], o.size[1]) for o in world.obstacles]
        rects += [(o.position[0], o.position[1], o.yaw, o.size[0], o.size[1]) for o in world.objects
                  if o.parent is None and o.id not in ignore]
        for x, y, yaw, sx, sy in rects:
            blocked |= _rect_distance(pts, x, y, yaw, sx, sy) < robot_radius
        # the bounds act as walls too
        blocked |= (pts[:, 0] < xmin + robot_radius) | (pts[:, 0] > xmax - robot_radius)
        blocked |= (pts[:, 1] < ymin + robot_radius) | (pts[:, 1] > ymax - robot_radius)
        self.blocked = blocked.reshape(self.nx, self.ny)

    def cell(self, x: float, y: float) -> tuple[int, int]:
        return (int((x - self.origin[0]) / self.res), int((y - self.origin[1]) / self.res))

    def center(self, i: int, j: int) -> tuple[float, float]:
        return (self.origin[0] + (i + 0.5) * self.res, self.origin[1] + (j + 0.5) * self.res)

    def free(self, x: float, y: float) -> bool:
        i, j = self.cell(x, y)
        return 0 <= i < self.nx and 0 <= j < self.ny and not self.blocked[i, j]

    def search(self, start: tuple[float, float]) -> np.ndarray | None:
        """Breadth-first search from ``start`` over the whole grid; the predecessor array, or None if blocked."""
        if not self.free(*start):
            return None
        s = self.cell(*start)
        prev = -np.ones((self.nx, self.ny, 2), np.int32)
        prev[s] = s
        q = deque([s])
        steps = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]
        blocked = self.blocked
        nx, ny = self.nx, self.ny
        while q:
            c = q.popleft()
            for di, dj in steps:
                i, j = c[0] + di, c[1] + dj
                if 0 <= i < nx and 0 <= j < ny and prev[i, j, 0] < 0 and not blocked[i, j]:
                    if di and dj and (blocked[c[0] + di, c[1]] or blocked[c[0], c[1] + dj]):
                        continue
                    prev[i, j] = c
                    q.append((i, j))
        return prev

    def path_from(self, prev: np.ndarray, start: tuple[float, float], goal: tuple[float, float]) -> list[tuple[float, float]] | None:
        """The path to ``goal`` in a ``search`` result from ``start``, shortened to waypoints; None if unreachable."""
        if not self.free(*goal):
            return None
        s, g = self.cell(*start), self.cell(*goal)
        if prev[g][0] < 0:
            return None
        cells = [g]
        while cells[-1] != s:
            cells.append(tuple(int(v) for v in prev[cells[-1]]))
        cells.reverse()
        pts = [start] + [self.center(*c) for c in cells[1:-1]] + [goal]
        return self._shorten(pts)

    def path(self, start: tuple[float, float], goal: tuple[float, float]) -> list[tuple[float, float]] | None:
        """Shortest 8-connected path from start to goal (both must be free), as waypoints; None if none."""
        prev = self.search(start)
        return None if prev is None else self.path_from(prev, start, goal)

    def line_free(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        n = max(2, int(math.hypot(b[0] - a[0], b[1] - a[1]) / (self.res / 2)) + 1)
        for t in np.linspace(0.0, 1.0, n):
            if not self.free(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])):
                return False
        return True

    def _shorten(self, pts: list[tuple[float, float]]) -> list[tuple[float, float]]:
        out = [pts[0]]
        i = 0
        while i < len(pts) - 1:
            j = len(pts) - 1
            while j > i + 1 and not self.line_free(pts[i], pts[j]):
                j -= 1
            out.append(pts[j])
            i = j
        return out


def _rect_distance(pts: np.ndarray, x: float, y: float, yaw: float, sx: float, sy: float) -> np.ndarray:
    """Distance from points (N, 2) to an oriented rectangle (0 inside)."""
    c, s = math.cos(yaw), math.sin(yaw)
    d = pts - (x, y)
    lx = np.abs(c * d[:, 0] + s * d[:, 1]) - sx / 2
    ly = np.abs(-s * d[:, 0] + c * d[:, 1]) - sy / 2
    return np.hypot(np.maximum(lx, 0), np.maximum(ly, 0))
