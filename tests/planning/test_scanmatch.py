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


def _drive_pipeline(scan_matching: bool):
    """The pipeline (truth detections, real map and lifter) on a drifting robot: per frame the error of the
    odometry's belief, of the pose the observations were lifted in, and of the map's top-particle pose."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "pipeline"))
    from pipeline_fakes import grounder

    from toolkit.classes import CLASS_NAMES
    from toolkit.config import RunConfig
    from toolkit.mapping.oracle import RegisteringSim, TruthBank
    from toolkit.perception.lift import Lifter
    from toolkit.pipeline.core import Pipeline

    world = generate_world(4, "indoor-rooms")
    drift = OdometryNoise(scale_sigma=0.03, yaw_bias_sigma=0.04, trans_sigma=0.003, rot_sigma=0.003)
    bank = TruthBank.per_class(CLASS_NAMES)
    sim = RegisteringSim(Simulator(world, seed=3, odometry_noise=drift), bank)
    cfg = RunConfig(mode="ep", particles=4, seed=0, scan_matching="on" if scan_matching else "off")
    pipe = Pipeline(cfg, world.bounds, grounder=grounder(), bank=bank, lifter=Lifter(world.sensing_range), warm_up=False,
                    sensing_range=world.sensing_range)
    pipe.instruct("retrieve the ball inside the box", sim.clock_ns)
    rows = []
    for k in range(70):
        f = sim.frame()
        res = pipe.step(f, odom_pose=sim.odom_pose)
        truth = sim.true_pose.translation[:2]
        rows.append((math.dist(f.base_pose.translation[:2], truth), math.dist(res.observed_from.translation[:2], truth),
                     math.dist(res.robot_pose.translation[:2], truth)))
        if not sim.advance(0.3, 0.25 * math.sin(k / 6.0), 1.0):
            sim.advance(-0.2, 0.8, 1.0)
    return np.array(rows)


def test_the_pipeline_maps_and_localizes_on_the_scan_matched_pose_by_default():
    from toolkit.config import RunConfig

    assert RunConfig().for_environment("indoor").scan_matches
    on, off = _drive_pipeline(True), _drive_pipeline(False)
    assert on[:, 0].max() > 0.3 and off[:, 0].max() > 0.3  # the odometry drifted in both
    late = slice(-20, None)
    # the observations are lifted in the corrected pose, and the map's pose follows it (its graphs trust it)
    assert on[late, 1].mean() < 0.5 * on[late, 0].mean()
    assert on[late, 2].mean() < 0.15
    assert on[late, 2].mean() < 0.5 * off[late, 2].mean()
