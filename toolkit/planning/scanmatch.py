"""Scan-to-map matching: the lidar corrects the wheel odometry's drift before anything uses the pose.

Wheel odometry drifts in heading (the Husky's skid steering: ~0.01 rad per metre), and a map built on
it smears: a wall seen again after 50 m of driving lands 0.3 m off, doorways close in the planner's
mask and objects are mapped twice. Navigation stacks therefore correct odometry with the laser
(correlative scan matching, Olson 2009): each scan's returns are scored against a likelihood field of
the occupancy grid built so far (a Gaussian of the distance to the nearest occupied cell) over a small
window of poses around the odometry's guess, coarse then fine, and the best pose wins when it explains
the scan clearly better than the guess. ``ScanMatcher`` keeps the running correction (map <- believed
map) that the pipeline applies to every frame's poses, so the map's particles, the lifter and the
planner all work from the corrected odometry.

Which returns (``match_returns``): among walls (the default) those within ``MAX_RANGE_M`` while there
are ``MIN_RETURNS`` of them (the near returns sit on the grid's cells most precisely), else every return
within ``FAR_RANGE_M`` when there are ``FAR_MIN_RETURNS``. In an open yard (``ScanMatcher(open_yard=True)``,
``RunConfig.scan_matching`` "open") always every return within ``FAR_RANGE_M``: a scan there has a few
dozen returns from rocks and furniture spread over 30 m, and many near returns come from one rock, which
fixes no heading (the robot turns about it: 0.02 -> 0.19 rad in 20 cycles beside one, outdoor-far 18
AP). The far ones are what fixes the heading (a 0.01 rad error moves a return 20 m out by 0.2 m, a cell
or two): with only the near ones the matcher had nothing to work with outdoors, the wheel odometry's
heading drift (the simulator's yaw bias, -0.007 rad per metre at seed 0) went uncorrected, 0.9-1.0 rad
after 130-170 m, and the map re-mapped boxes it had already looked into at drifted places
(docs/pipeline.md, "Scan matching").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..messages import LaserScan
from ..transforms import Transform
from .grid import OccupancyGrid

SIGMA_M = 0.15  # spread of the likelihood field around an occupied cell (wider than a cell: a smooth peak)
MIN_SCANS = 10  # the grid must hold this many scans before it is matched against
MIN_RETURNS = 40  # returns within MAX_RANGE_M a scan needs to be matched on those alone
FAR_RANGE_M = 20.0  # ... else every return within this (an open yard: rocks and furniture far apart)
FAR_MIN_RETURNS = 15  # ... when there are this many (fewer: nothing to match)
MIN_GAIN = 0.03  # the best pose must raise the mean likelihood by this much over the guess
# the odometry's guess as a prior: a pose this far from it costs half the prior weight of likelihood
PRIOR_XY_M, PRIOR_YAW, PRIOR_WEIGHT = 0.15, 0.04, 0.05
MAX_RANGE_M = 8.0  # the near returns, used alone where there are enough of them (walls around)
BEAM_STRIDE = 3
COARSE_XY_M, COARSE_STEPS = 0.06, 4  # +- 0.24 m
COARSE_YAW, COARSE_YAW_STEPS = 0.012, 5  # +- 0.06 rad (3.4 degrees)
FINE_XY_M, FINE_YAW = 0.02, 0.004  # one step either side of the coarse best, three levels


@dataclass(frozen=True)
class Match:
    pose: Transform  # map <- base_link, matched
    score: float  # mean likelihood of the returns at the matched pose
    guess_score: float  # ... at the guess
    accepted: bool


class ScanMatcher:
    """The running correction of the believed (odometry) pose by scan matching; see the module docstring."""

    def __init__(self, open_yard: bool = False) -> None:
        self.open_yard = open_yard  # match on every return within FAR_RANGE_M (``match_returns``)
        self.correction = Transform()  # map <- believed map
        self.matches = 0
        self.accepted = 0
        self._field: np.ndarray | None = None
        self._field_scans = -1

    def corrected(self, believed: Transform) -> Transform:
        return self.correction @ believed

    def update(self, grid: OccupancyGrid, scan: LaserScan, believed: Transform) -> Match | None:
        """Match ``scan`` (taken at ``believed``, map <- base_link before correction) against ``grid``;
        an accepted match moves the correction. None while the grid is too young or the scan too empty."""
        if grid.scans < MIN_SCANS:
            return None
        pts = match_returns(scan, open_yard=self.open_yard)
        if pts is None:
            return None
        field = self._likelihood(grid)
        guess = self.corrected(believed)
        m = match_scan(field, grid, pts, guess)
        self.matches += 1
        if m.accepted:
            self.accepted += 1
            self.correction = m.pose @ believed.inverse()
        return m

    def _likelihood(self, grid: OccupancyGrid) -> np.ndarray:
        if self._field is None or self._field_scans != grid.scans:
            self._field = likelihood_field(grid)
            self._field_scans = grid.scans
        return self._field


def likelihood_field(grid: OccupancyGrid) -> np.ndarray:
    """exp(-d^2 / 2 sigma^2) of each cell's distance d to the nearest lidar-occupied cell."""
    occ = grid.walls()
    if not occ.any():
        return np.zeros(occ.shape)
    d = np.asarray(ndimage.distance_transform_edt(~occ)) * grid.resolution
    return np.exp(-0.5 * (d / SIGMA_M) ** 2)


def match_returns(scan: LaserScan, *, open_yard: bool = False) -> np.ndarray | None:
    """The return points (base_link) a scan is matched on: the near ones where there are enough of them,
    else the far ones too; in an open yard always the far ones too (the module docstring). None when there
    are too few."""
    if not open_yard:
        pts = _returns(scan)
        if len(pts) >= MIN_RETURNS:
            return pts
    pts = _returns(scan, FAR_RANGE_M)
    return pts if len(pts) >= FAR_MIN_RETURNS else None


def _returns(scan: LaserScan, max_range_m: float = MAX_RANGE_M) -> np.ndarray:
    """(N, 2) return points in base_link, within ``max_range_m``."""
    r = np.asarray(scan.ranges, dtype=np.float64)[::BEAM_STRIDE]
    a = scan.angle_min + scan.angle_increment * np.arange(0, len(scan.ranges), BEAM_STRIDE)
    ok = np.isfinite(r) & (r >= scan.range_min) & (r < min(scan.range_max, max_range_m))
    local = np.stack([r[ok] * np.cos(a[ok]), r[ok] * np.sin(a[ok]), np.zeros(int(ok.sum()))], axis=1)
    return scan.sensor_pose.apply(local)[:, :2] if len(local) else np.zeros((0, 2))


def _scores(field: np.ndarray, grid: OccupancyGrid, pts: np.ndarray, xs: np.ndarray, ys: np.ndarray,
            yaws: np.ndarray) -> np.ndarray:
    """(yaws, xs, ys): the mean likelihood of ``pts`` (base_link) at every pose of the three axes' product."""
    h, w = field.shape
    out = np.empty((len(yaws), len(xs), len(ys)))
    padded = np.pad(field, 1)  # returns off the grid read the zero border
    for k, t in enumerate(yaws):
        c, s = math.cos(t), math.sin(t)
        px = pts[:, 0] * c - pts[:, 1] * s
        py = pts[:, 0] * s + pts[:, 1] * c
        col = np.floor((px[None, :] + xs[:, None] - grid.bounds[0]) / grid.resolution).astype(np.int64)
        row = np.floor((py[None, :] + ys[:, None] - grid.bounds[1]) / grid.resolution).astype(np.int64)
        col = np.clip(col + 1, 0, w + 1)
        row = np.clip(row + 1, 0, h + 1)
        out[k] = padded[row[None, :, :], col[:, None, :]].mean(axis=2)
    return out


def match_scan(field: np.ndarray, grid: OccupancyGrid, pts: np.ndarray, guess: Transform) -> Match:
    """The best pose for return points ``pts`` (base_link) near ``guess`` on the likelihood ``field``."""
    gx, gy, gt = float(guess.translation[0]), float(guess.translation[1]), guess.yaw
    base = float(_scores(field, grid, pts, np.array([gx]), np.array([gy]), np.array([gt]))[0, 0, 0])
    best = (base, gx, gy, gt)
    steps = [(COARSE_XY_M, COARSE_STEPS, COARSE_YAW, COARSE_YAW_STEPS)] + [(FINE_XY_M / 2**i, 1, FINE_YAW / 2**i, 1)
                                                                         for i in range(3)]
    for dxy, n, dyaw, m in steps:
        cx, cy, ct = best[1], best[2], best[3]
        xs = cx + dxy * np.arange(-n, n + 1)
        ys = cy + dxy * np.arange(-n, n + 1)
        yaws = ct + dyaw * np.arange(-m, m + 1)
        sc = _scores(field, grid, pts, xs, ys, yaws) - PRIOR_WEIGHT * 0.5 * (
            ((xs[None, :, None] - gx) ** 2 + (ys[None, None, :] - gy) ** 2) / PRIOR_XY_M**2
            + ((yaws[:, None, None] - gt) / PRIOR_YAW) ** 2)
        k, i, j = np.unravel_index(int(np.argmax(sc)), sc.shape)
        if sc[k, i, j] > best[0]:
            best = (float(sc[k, i, j]), float(xs[i]), float(ys[j]), float(yaws[k]))
    accepted = best[0] >= base + MIN_GAIN
    pose = Transform.from_xy_yaw(best[1], best[2], best[3]) if accepted else guess
    return Match(pose, best[0], base, accepted)
