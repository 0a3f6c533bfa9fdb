"""Goal poses next to a target: a free spot from which the wrist camera sees the target, facing it.

The wrist camera looks ahead and down from about 1.06 m, so an object is seen only between two
distances (the image's top and bottom rows), and an object inside an open box only from close and
high enough to look over the box's wall. The goal puts the target at ``VIEW_FRACTION`` of the way
from the optical axis to the image's bottom row: steep enough to see into a box, with margin below.
The stand-off follows from the mount (``ViewGeometry.from_mount``) and the target's height.
Candidates on a circle around the target are kept when the inflated grid leaves them free; the one
nearest the robot wins (ties broken by angle, deterministically). Spots from which the lidar grid shows
a wall or cabinet between the camera and the target (``in_sight``) count only when no spot has a
clear line of sight: in a building the nearest spot on the circle is often in the next room.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..messages import CameraIntrinsics, WorldObject
from ..transforms import Transform
from .grid import ROBOT_RADIUS_M, OccupancyGrid

CANDIDATES = 24
KEEP_RATIO = 1.3  # the goal kept for a target stays while its path is at most this times the best one's,
KEEP_SLACK_M = 1.0  # plus this much: the goal does not jump sides as each step's path lengths shift
AVOID_RADIUS_M = 0.8
VIEW_FRACTION = 0.8
SIGHT_MARGIN_M = 0.35  # the line of sight is checked up to this far beyond the target's footprint


@dataclass(frozen=True)
class ViewGeometry:
    """Where the camera sits on the base and where it looks (from base_link <- camera optical)."""

    height_m: float = 1.063
    forward_m: float = 0.51
    pitch_rad: float = math.radians(30.0)  # below the horizon
    half_vfov_rad: float = math.atan(120.0 / 307.5)

    @staticmethod
    def from_mount(camera_in_base: Transform, intrinsics: CameraIntrinsics) -> "ViewGeometry":
        m = camera_in_base.matrix()
        z_axis = m[:3, 2]  # optical axis in base_link
        pitch = math.atan2(-z_axis[2], math.hypot(z_axis[0], z_axis[1]))
        half = math.atan2(intrinsics.height - intrinsics.cy, intrinsics.fy)
        return ViewGeometry(float(m[2, 3]), float(np.hypot(m[0, 3], m[1, 3])), pitch, half)

    def standoff(self, target_z: float) -> float:
        """Horizontal distance base_link -> target centre that puts the target low in the image."""
        dep = self.pitch_rad + VIEW_FRACTION * self.half_vfov_rad
        drop = max(self.height_m - target_z, 0.1)
        return self.forward_m + drop / math.tan(dep)


def goal_radius(target: WorldObject, view: ViewGeometry) -> float:
    clearance = 0.5 * math.hypot(target.size[0], target.size[1]) + ROBOT_RADIUS_M  # never closer than this
    return max(view.standoff(float(target.position[2])), clearance)


def goal_near(target: WorldObject, robot_xy: tuple[float, float], grid: OccupancyGrid | None = None, *,
              view: ViewGeometry = ViewGeometry(), avoid: Sequence[tuple[float, float]] = (),
              blocked: np.ndarray | None = None, reach: np.ndarray | None = None,
              keep: tuple[float, float] | None = None, sight_only: bool = False) -> tuple[float, float, float] | None:
    """(x, y, yaw) next to ``target``: free in ``grid`` if given, nearest to the robot, facing the target.

    With ``blocked`` (the planner's obstacle mask over ``grid``) spots are checked against it instead of
    the plain inflated grid; with ``reach`` (path lengths in cells from the robot, -1 unreachable,
    ``astar.path_distances``) only reachable spots count and "nearest" means the shortest path.
    Spots within ``AVOID_RADIUS_M`` of ``avoid`` (viewpoints already tried for this place) are skipped
    while others remain, so a hypothesis the camera could not check from one side is seen from another.
    ``keep`` (the goal chosen for this target before) wins while it is still a free, reachable stand-off
    whose path is within ``KEEP_RATIO`` x + ``KEEP_SLACK_M`` of the nearest spot's. ``sight_only``: only
    spots with a clear line of sight count, and None is returned when there is none.
    """
    tx, ty = float(target.position[0]), float(target.position[1])
    rad = goal_radius(target, view)
    toward = math.atan2(robot_xy[1] - ty, robot_xy[0] - tx)  # the side facing the robot first
    near = 0.5 * math.hypot(target.size[0], target.size[1]) + SIGHT_MARGIN_M  # its own container or support
    walls = grid.walls() if grid is not None else None
    has_walls = walls is not None and bool(walls.any())
    best = None
    spare: tuple[tuple[bool, float, float], float, float] | None = None  # the best spot already tried
    passes = (True,) if sight_only and has_walls else (True, False) if has_walls else (False,)
    for scale, sight in ((sc, s) for s in passes for sc in (1.0, 1.2, 1.45)):
        if best is not None:
            break
        for k in range(CANDIDATES):
            a = toward + 2 * math.pi * k / CANDIDATES
            gx, gy = tx + scale * rad * math.cos(a), ty + scale * rad * math.sin(a)
            d = math.hypot(gx - robot_xy[0], gy - robot_xy[1])
            if grid is not None:
                if not grid.contains(gx, gy):
                    continue
                cell = grid.to_cell(gx, gy)
                if blocked is not None:
                    if blocked[cell]:
                        continue
                elif not grid.is_free(gx, gy):
                    continue
                if reach is not None:
                    if reach[cell] < 0:
                        continue
                    d = float(reach[cell]) * grid.resolution
            gap = min((math.hypot(gx - ax, gy - ay) for ax, ay in avoid), default=math.inf)
            tried = gap < AVOID_RADIUS_M
            # the line of sight is traced only where it decides something: a sight pass, or a tried spot's rank
            clear = (grid is None or walls is None or not (sight or tried)
                     or in_sight(grid, walls, (gx, gy), (tx, ty), near))
            if tried:
                # every usable spot may have been tried: then the one farthest from all tried (in sight
                # first), so the robot goes round the target instead of standing where it failed
                key = (clear, gap, -d)
                if spare is None or key > spare[0]:
                    spare = (key, gx, gy)
                continue
            if sight and not clear:
                continue
            if best is None or d < best[0] - 1e-9:
                best = (d, gx, gy)
    if best is None and sight_only:
        return None
    if best is None and spare is not None:
        gx, gy = spare[1], spare[2]
    elif best is None:  # nothing free around it (grid still empty near it): the side facing the robot
        gx, gy = tx + rad * math.cos(toward), ty + rad * math.sin(toward)
    else:
        gx, gy = best[1], best[2]
        kd = _kept_distance(keep, (tx, ty), rad, robot_xy, grid, blocked, reach, avoid)
        if (kd is not None and keep is not None and grid is not None and walls is not None and in_sight(grid, walls, (gx, gy), (tx, ty), near)
                and not in_sight(grid, walls, keep, (tx, ty), near)):
            kd = None  # a wall came up between the kept spot and the target
        if keep is not None and kd is not None and kd <= KEEP_RATIO * best[0] + KEEP_SLACK_M:
            gx, gy = keep
    return gx, gy, math.atan2(ty - gy, tx - gx)


def in_sight(grid: OccupancyGrid, walls: np.ndarray, spot: tuple[float, float], target: tuple[float, float],
             near_m: float) -> bool:
    """No occupied lidar cell (``OccupancyGrid.walls``) on the segment from ``spot`` to within ``near_m``
    of ``target`` (the target's own container or table may stand there)."""
    dx, dy = target[0] - spot[0], target[1] - spot[1]
    length = math.hypot(dx, dy) - near_m
    if length <= 0:
        return True
    n = int(length / (0.5 * grid.resolution)) + 1
    t = np.linspace(0.0, length / math.hypot(dx, dy), n)
    xs, ys = spot[0] + t * dx, spot[1] + t * dy
    c = ((xs - grid.bounds[0]) / grid.resolution).astype(np.int64)
    r = ((ys - grid.bounds[1]) / grid.resolution).astype(np.int64)
    ok = (c >= 0) & (c < grid.width) & (r >= 0) & (r < grid.height)
    return not bool(walls[r[ok], c[ok]].any())


def _kept_distance(keep, target_xy, rad, robot_xy, grid, blocked, reach, avoid) -> float | None:
    """The path (or straight-line) distance to ``keep`` when it is still a usable stand-off, else None."""
    if keep is None:
        return None
    r = math.dist(keep, target_xy)
    if not (0.9 * rad <= r <= 1.5 * rad) or any(math.dist(keep, a) < AVOID_RADIUS_M for a in avoid):
        return None
    if grid is None:
        return math.dist(keep, robot_xy)
    if not grid.contains(*keep):
        return None
    cell = grid.to_cell(*keep)
    if (blocked[cell] if blocked is not None else not grid.is_free(*keep)):
        return None
    if reach is not None:
        return float(reach[cell]) * grid.resolution if reach[cell] >= 0 else None
    return math.dist(keep, robot_xy)
