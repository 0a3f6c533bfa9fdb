"""An occupancy grid built from 2D lidar scans (log-odds), and the inflated obstacle mask planners use.

Cells start unknown (log-odds 0). Each scan marks the cells its beams cross as free and the cell of each
return as occupied. A second layer holds what the depth camera sees below and above the lidar's plane
(``update_depth``, points from ``planning.depth``): obstacle points raise their cell, floor points lower
it. A cell is occupied when either layer says so. Planning treats unknown as free (the robot explores
optimistically) and inflates occupied cells by the robot's radius so paths keep the Husky's footprint
off obstacles.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from ..messages import LaserScan
from ..transforms import Transform

L_FREE = -0.4
L_OCC = 0.85
L_MIN, L_MAX = -2.0, 3.5
OCC_THRESHOLD = 0.6  # log-odds above which a cell counts as occupied
D_OCC = 0.9  # depth layer: one frame's obstacle points make a cell occupied
D_FREE = -0.3  # floor points clear it over a few frames (noise and the robot's own drift)
D_MIN_POINTS = 2  # points of one frame in a cell before it counts as an obstacle (single-pixel noise)
ROBOT_RADIUS_M = 0.45  # Husky A200 is 0.99 x 0.67 m: half the diagonal is 0.6 (turning in place), half the width 0.34


class OccupancyGrid:
    """A 2D grid over ``bounds`` (xmin, ymin, xmax, ymax) in the map frame, ``resolution`` metres per cell."""

    def __init__(self, bounds: tuple[float, float, float, float], resolution: float = 0.1, *, max_update_range_m: float = 10.0,
                 beam_stride: int = 2) -> None:
        self.bounds = tuple(float(b) for b in bounds)
        self.resolution = float(resolution)
        xmin, ymin, xmax, ymax = self.bounds
        self.width = max(1, int(math.ceil((xmax - xmin) / self.resolution)))
        self.height = max(1, int(math.ceil((ymax - ymin) / self.resolution)))
        self.logodds = np.zeros((self.height, self.width), dtype=np.float32)  # [row = y, col = x]
        self.depth_logodds = np.zeros((self.height, self.width), dtype=np.float32)  # the camera's layer
        self.max_update_range_m = max_update_range_m
        self.beam_stride = max(1, beam_stride)
        self.scans = 0
        self._inflated: np.ndarray | None = None
        self._inflated_radius = -1.0

    # -- coordinates -------------------------------------------------------------------------------
    def to_cell(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of a map point, clipped into the grid."""
        c = int((x - self.bounds[0]) / self.resolution)
        r = int((y - self.bounds[1]) / self.resolution)
        return min(max(r, 0), self.height - 1), min(max(c, 0), self.width - 1)

    def to_point(self, cell: tuple[int, int]) -> tuple[float, float]:
        r, c = cell
        return self.bounds[0] + (c + 0.5) * self.resolution, self.bounds[1] + (r + 0.5) * self.resolution

    def contains(self, x: float, y: float) -> bool:
        return self.bounds[0] <= x < self.bounds[2] and self.bounds[1] <= y < self.bounds[3]

    # -- updates -----------------------------------------------------------------------------------
    def update_scan(self, scan: LaserScan, base_pose: Transform) -> None:
        """Integrate one scan taken at ``base_pose`` (map <- base_link)."""
        laser = base_pose @ scan.sensor_pose
        ox, oy = laser.translation[0], laser.translation[1]
        yaw0 = laser.yaw
        ranges = np.asarray(scan.ranges, dtype=np.float64)[:: self.beam_stride]
        angles = scan.angle_min + scan.angle_increment * np.arange(0, len(scan.ranges), self.beam_stride)
        finite = np.isfinite(ranges) & (ranges >= scan.range_min)
        hit = finite & (ranges < min(scan.range_max, self.max_update_range_m))
        free_len = np.where(finite, np.minimum(ranges, self.max_update_range_m), self.max_update_range_m)
        theta = yaw0 + angles
        step = self.resolution * 0.7
        n = int(math.ceil(free_len.max(initial=0.0) / step))
        if n > 0:
            s = np.arange(n) * step  # samples along each beam
            mask = s[None, :] < (free_len[:, None] - self.resolution)
            px = ox + np.cos(theta)[:, None] * s[None, :]
            py = oy + np.sin(theta)[:, None] * s[None, :]
            self._add(px[mask], py[mask], L_FREE)
        hx = ox + np.cos(theta[hit]) * ranges[hit]
        hy = oy + np.sin(theta[hit]) * ranges[hit]
        self._add(hx, hy, L_OCC)
        np.clip(self.logodds, L_MIN, L_MAX, out=self.logodds)
        self.scans += 1
        self._inflated = None

    def update_depth(self, obstacles: np.ndarray, floor: np.ndarray) -> None:
        """Integrate one depth frame's points (map x, y; ``planning.depth.depth_points``): cells with at
        least ``D_MIN_POINTS`` obstacle points go up, cells with floor points and none go down."""
        occ = self._cells(obstacles)
        cells, counts = np.unique(occ, return_counts=True)
        hit = cells[counts >= D_MIN_POINTS]
        free = np.setdiff1d(self._cells(floor), occ)
        flat = self.depth_logodds.reshape(-1)
        flat[hit] += D_OCC
        flat[free] += D_FREE
        np.clip(self.depth_logodds, L_MIN, L_MAX, out=self.depth_logodds)
        self._inflated = None

    def _cells(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        c = np.floor((xy[:, 0] - self.bounds[0]) / self.resolution).astype(np.int64)
        r = np.floor((xy[:, 1] - self.bounds[1]) / self.resolution).astype(np.int64)
        ok = (c >= 0) & (c < self.width) & (r >= 0) & (r < self.height)
        return r[ok] * self.width + c[ok]

    def _add(self, xs: np.ndarray, ys: np.ndarray, value: float) -> None:
        c = ((xs - self.bounds[0]) / self.resolution).astype(np.int64)
        r = ((ys - self.bounds[1]) / self.resolution).astype(np.int64)
        ok = (c >= 0) & (c < self.width) & (r >= 0) & (r < self.height)
        if not ok.any():
            return
        flat = np.unique(r[ok] * self.width + c[ok])  # each cell once per scan
        self.logodds.reshape(-1)[flat] += value

    def mark_occupied_box(self, x: float, y: float, sx: float, sy: float) -> None:
        """Mark an axis-aligned footprint occupied (objects the map knows, lower than the lidar plane)."""
        r0, c0 = self.to_cell(x - sx / 2, y - sy / 2)
        r1, c1 = self.to_cell(x + sx / 2, y + sy / 2)
        self.logodds[r0 : r1 + 1, c0 : c1 + 1] = L_MAX
        self._inflated = None

    # -- queries -----------------------------------------------------------------------------------
    def occupied(self) -> np.ndarray:
        return (self.logodds > OCC_THRESHOLD) | (self.depth_logodds > OCC_THRESHOLD)

    def walls(self) -> np.ndarray:
        """Cells the lidar's plane (0.30 m) finds occupied: walls, cabinets, what the camera cannot see past."""
        return self.logodds > OCC_THRESHOLD

    def known_free(self) -> np.ndarray:
        return self.logodds < -OCC_THRESHOLD

    def blocked(self, radius_m: float = ROBOT_RADIUS_M) -> np.ndarray:
        """Cells the robot's centre may not enter: occupied cells dilated by ``radius_m``, and the border."""
        if self._inflated is not None and self._inflated_radius == radius_m:
            return self._inflated
        occ = self.occupied()
        if occ.any() and radius_m > 0:
            dist = ndimage.distance_transform_edt(~occ) * self.resolution
            out = dist <= radius_m
        else:
            out = occ.copy()
        k = max(1, int(round(radius_m / self.resolution)))
        out[:k, :] = out[-k:, :] = True
        out[:, :k] = out[:, -k:] = True
        self._inflated, self._inflated_radius = out, radius_m
        return out

    def is_free(self, x: float, y: float, radius_m: float = ROBOT_RADIUS_M) -> bool:
        if not self.contains(x, y):
            return False
        return not bool(self.blocked(radius_m)[self.to_cell(x, y)])
