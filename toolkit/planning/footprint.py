"""The robot's body against the known obstacles: does a command sweep the Husky's rectangle into them?

The planner keeps the robot's *centre* ``ROBOT_RADIUS_M`` (0.45 m) from obstacles, but the body is a
0.99 x 0.67 m rectangle: turning in place its corners sweep a circle of 0.60 m, and its front reaches
0.495 m ahead. Among low floor objects (clutter) an in-place turn at a waypoint or at the goal therefore
hits things the path itself kept clear of; the simulator (and a real base) stops the turn, and the
cycle's next commands then run with the wrong heading. ``BodyCheck`` samples the rectangle along a
command (turns in ``TURN_STEP_RAD`` steps, straight moves in ``MOVE_STEP_M`` steps) against the
occupancy grid's occupied cells (lidar and depth layers) and the remembered bump marks, so the executive
can turn the other way round, back off first, or stop short (``Executive._guard``).

Cells under the body where it stands now are not counted: the robot is there, so whatever the grid
says of them (depth noise, a pose estimate a few centimetres off) cannot stop it from leaving.
"""

from __future__ import annotations

import math
from typing import Iterable

import numpy as np

from .controller import Command
from .grid import OccupancyGrid

BODY_LENGTH_M = 0.99  # Husky A200 (the simulator's FOOTPRINT)
BODY_WIDTH_M = 0.67
SAMPLE_M = 0.05  # spacing of the body's sample points (half a grid cell)
TURN_STEP_RAD = 0.08  # a corner 0.6 m out moves 5 cm per step
MOVE_STEP_M = 0.05
BUMP_RADIUS_M = 0.1  # a bump mark's extent, as the planning mask has it


def body_points(length_m: float = BODY_LENGTH_M, width_m: float = BODY_WIDTH_M, spacing_m: float = SAMPLE_M) -> np.ndarray:
    """(N, 2) points covering the rectangle in base_link (x ahead), edges included."""
    nx = max(2, int(math.ceil(length_m / spacing_m)) + 1)
    ny = max(2, int(math.ceil(width_m / spacing_m)) + 1)
    xs = np.linspace(-length_m / 2, length_m / 2, nx)
    ys = np.linspace(-width_m / 2, width_m / 2, ny)
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


_BODY = body_points()


class BodyCheck:
    """Occupied cells (lidar, depth, bump marks) for checking the body at poses near ``pose``."""

    def __init__(self, grid: OccupancyGrid, pose: tuple[float, float, float],
                 bumps: Iterable[tuple[float, float]] = ()) -> None:
        self.grid = grid
        occ = grid.occupied().copy()
        res = grid.resolution
        k = int(math.ceil(BUMP_RADIUS_M / res))
        for bx, by in bumps:
            r, c = grid.to_cell(bx, by)
            occ[max(r - k, 0): r + k + 1, max(c - k, 0): c + k + 1] = True
        rows, cols, inside = self._cells(*pose)
        occ[rows[inside], cols[inside]] = False  # where it stands now
        self.occ = occ

    def _cells(self, x: float, y: float, yaw: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c, s = math.cos(yaw), math.sin(yaw)
        px = x + c * _BODY[:, 0] - s * _BODY[:, 1]
        py = y + s * _BODY[:, 0] + c * _BODY[:, 1]
        g = self.grid
        cols = np.floor((px - g.bounds[0]) / g.resolution).astype(np.int64)
        rows = np.floor((py - g.bounds[1]) / g.resolution).astype(np.int64)
        inside = (cols >= 0) & (cols < g.width) & (rows >= 0) & (rows < g.height)
        return rows, cols, inside

    def hits(self, x: float, y: float, yaw: float) -> bool:
        """Does the body at (x, y, yaw) overlap an occupied cell or leave the grid?"""
        rows, cols, inside = self._cells(x, y, yaw)
        return bool((~inside).any() or self.occ[rows[inside], cols[inside]].any())

    def turn_free(self, x: float, y: float, yaw: float, angle: float) -> bool:
        """Can the body turn in place by ``angle`` (signed, radians) from ``yaw``?"""
        n = max(1, int(math.ceil(abs(angle) / TURN_STEP_RAD)))
        return not any(self.hits(x, y, yaw + angle * (i / n)) for i in range(1, n + 1))

    def free_run(self, x: float, y: float, yaw: float, dist: float) -> float:
        """How far (signed like ``dist``: negative backwards) the body can drive straight before it would
        overlap something: ``dist`` itself when the whole move is free."""
        n = max(1, int(math.ceil(abs(dist) / MOVE_STEP_M)))
        c, s = math.cos(yaw), math.sin(yaw)
        for i in range(1, n + 1):
            d = dist * (i / n)
            if self.hits(x + d * c, y + d * s, yaw):
                return dist * ((i - 1) / n)
        return dist

    def commands_free(self, pose: tuple[float, float, float], commands: Iterable[Command]) -> bool:
        """Is every command of the sequence free (turns in place and straight moves; arcs are sampled)?"""
        x, y, yaw = pose
        for c in commands:
            if c.v_mps == 0.0:
                a = c.w_radps * c.dt_s
                if a and not self.turn_free(x, y, yaw, a):
                    return False
                yaw += a
            elif c.w_radps == 0.0:
                d = c.v_mps * c.dt_s
                if abs(self.free_run(x, y, yaw, d) - d) > 1e-9:
                    return False
                x, y = x + d * math.cos(yaw), y + d * math.sin(yaw)
            else:  # an arc: sample it
                n = max(1, int(math.ceil(max(abs(c.v_mps * c.dt_s) / MOVE_STEP_M, abs(c.w_radps * c.dt_s) / TURN_STEP_RAD))))
                h = c.dt_s / n
                for _ in range(n):
                    yaw += c.w_radps * h
                    x, y = x + c.v_mps * h * math.cos(yaw), y + c.v_mps * h * math.sin(yaw)
                    if self.hits(x, y, yaw):
                        return False
        return True
