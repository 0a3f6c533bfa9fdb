"""Scan-to-map matching (planning/scanmatch.py) on the simulator's lidar: offsets are recovered, the
running correction keeps a drifting odometry on the map."""

import math

import numpy as np

from toolkit.planning.grid import OccupancyGrid
from toolkit.planning.scanmatch import MIN_SCANS, ScanMatcher, _returns, likelihood_field, match_scan
from toolkit.sim.generate import generate_world
from toolkit.sim.simulator import OdometryNoise, Simulator
from toolkit.transforms import Transform


def _mapped(world, steps: int = 30):
    sim = Simulator(world, seed=0)
    g = OccupancyGrid(world.bounds, 0.1)
    for _ in range(steps):
        g.update_scan(sim.frame().scan, sim.true_pose)
        sim.advance(0.3, 0.15, 1.0)
    return sim, g


def test_an_offset_guess_is_pulled_back_onto_the_walls():
    sim, g = _mapped(generate_world(4, "indoor-rooms"))
    truth = sim.true_pose
    field, pts = likelihood_field(g), _returns(sim.frame().scan)
    for dx, dy, dyaw in [(0.12, -0.06, 0.0), (-0.1, 0.1, 0.02)]:
        guess = Transform.from_xy_yaw(truth.translation[0] + dx, truth.translation[1] + dy, truth.yaw + dyaw)
        m = match_scan(field, g, pts, guess)
        assert m.accepted and m.score > m.guess_score
        err = math.dist(m.pose.translation[:2], truth.translation[:2])
        assert err < 0.5 * math.hypot(dx, dy)
    m = match_scan(field, g, pts, truth)  # already right: no move
    assert not m.accepted and m.pose is truth


def test_the_correction_holds_a_drifting_odometry_on_the_map():
    world = generate_world(4, "indoor-rooms")
    drift = OdometryNoise(scale_sigma=0.03, yaw_bias_sigma=0.04, trans_sigma=0.003, rot_sigma=0.003)
    sim = Simulator(world, seed=3, odometry_noise=drift)
    grid = OccupancyGrid(world.bounds, 0.1)
    matcher = ScanMatcher()
    raw, fixed = [], []
    for k in range(80):
        f = sim.frame()
        matcher.update(grid, f.scan, f.base_pose)
        pose = matcher.corrected(f.base_pose)
        grid.update_scan(f.scan, pose)
        truth = sim.true_pose.translation[:2]
        raw.append(math.dist(f.base_pose.translation[:2], truth))
        fixed.append(math.dist(pose.translation[:2], truth))
        if not sim.advance(0.3, 0.25 * math.sin(k / 6.0), 1.0):
            sim.advance(-0.2, 0.8, 1.0)
    assert matcher.matches >= 80 - MIN_SCANS - 1 and matcher.accepted > 0
    assert max(raw) > 0.3  # the odometry drifted
    assert np.mean(fixed[-20:]) < 0.5 * np.mean(raw[-20:])
