"""Scan matching in an open yard (planning/scanmatch.py): few returns, all far; the heading drift of the
wheel odometry is held by the far ones."""

import math

from toolkit.config import RunConfig
from toolkit.planning.grid import OccupancyGrid
from toolkit.planning.scanmatch import ScanMatcher
from toolkit.sim.simulator import OdometryNoise, Simulator
from toolkit.sim.world import Obstacle, Pose2D, WorldSpec


def _yard() -> WorldSpec:
    """A 24 x 24 m yard with five rocks and nothing else: a scan has 23 returns within 8 m on average (the
    matcher wants 40 there), 45 within 20 m."""
    rocks = [(5.0, 5.0), (19.0, 6.0), (12.0, 21.0), (3.0, 16.0), (20.0, 20.0)]
    obstacles = tuple(Obstacle(f"rock_{k}", "box", x, y, 0.4 * k, (1.0, 1.2, 1.0)) for k, (x, y) in enumerate(rocks))
    return WorldSpec("yard", "outdoor", (0.0, 0.0, 24.0, 24.0), 7.0, Pose2D(12.0, 10.0, 0.0), obstacles, ())


def _heading_errors(world: WorldSpec, matcher: ScanMatcher | None, steps: int = 120) -> list[float]:
    sim = Simulator(world, seed=1, odometry_noise=OdometryNoise())  # the default noise: a heading bias of -0.0089 rad/m at this seed
    grid = OccupancyGrid(world.bounds, 0.12)
    errs = []
    for k in range(steps):
        scan, believed = sim.scan(), sim.believed_pose
        if matcher is not None:
            matcher.update(grid, scan, believed)
            believed = matcher.corrected(believed)
        grid.update_scan(scan, believed)
        errs.append(abs((believed.yaw - sim.true_pose.yaw + math.pi) % (2 * math.pi) - math.pi))
        assert sim.advance(0.4, 0.1, 1.0)  # two laps of a 4 m circle round the yard's middle, clear of the rocks
    return errs


def test_an_open_yard_is_matched_on_its_far_returns():
    world = _yard()
    raw = _heading_errors(world, None)
    assert raw[-1] > 0.3  # the odometry's heading drifted (44 m driven)
    for matcher in (ScanMatcher(), ScanMatcher(open_yard=True)):  # the far returns as a fallback, or always
        _holds_heading(world, matcher, raw)
    outdoor = RunConfig().for_environment("outdoor")  # "auto" matches outdoors too ("open"), the map not trusting
    assert outdoor.scan_matching == "open" and outdoor.scan_matches and not outdoor.trusts_scan_matching  # it to cm


def _holds_heading(world: WorldSpec, matcher: ScanMatcher, raw: list[float]) -> None:
    fixed = _heading_errors(world, matcher)
    # the heading the young grid was built in (MIN_SCANS unmatched scans) is held from then on
    assert max(fixed[20:]) - fixed[20] < 0.05 and fixed[-1] < 0.25 * raw[-1]
    assert matcher.accepted > 10  # the sparse scans were matched (the near returns alone are too few)
