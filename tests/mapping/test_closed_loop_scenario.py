"""The scenario again, driving toolkit.sim.simulator.Simulator: drifting wheel odometry, believed poses."""

import math

import numpy as np
import pytest

from toolkit.messages import Annotation
from toolkit.mapping import MapConfig, SemanticMap
from toolkit.mapping.oracle import oracle_observations_gt

ANNOTATIONS = [Annotation("exists", "box"), Annotation("exists", "ball"), Annotation("relation", "ball", "inside", "box")]
CLASSES = {"ball", "box"}


def _drive(sim, goal, look_at=None, cycle_s=0.6, max_cycles=60):
    """One perception cycle at a time (at most 0.3 m): turn to the goal, drive, then face ``look_at``."""
    for _ in range(max_cycles):
        x, y, _ = sim.true_pose.translation
        yaw = sim.true_pose.yaw
        d = math.hypot(goal[0] - x, goal[1] - y)
        target = goal if d > 0.05 else look_at
        if target is None:
            return
        err = (math.atan2(target[1] - y, target[0] - x) - yaw + math.pi) % (2 * math.pi) - math.pi
        if d <= 0.05 and abs(err) < 0.05:
            return
        if abs(err) > 0.3 or d <= 0.05:
            sim.advance(0.0, float(np.clip(err / cycle_s, -1.5, 1.5)), cycle_s)
        else:
            sim.advance(min(0.5, d / cycle_s), float(np.clip(err / cycle_s, -1.0, 1.0)), cycle_s)
        yield


def test_closed_loop_with_drifting_odometry():
    try:
        from toolkit.sim.simulator import OdometryNoise, Simulator
        from toolkit.sim.world import load_world
    except ImportError as e:
        pytest.skip(f"simulator not available: {e}")
    world = load_world("indoor-controlled")
    sim = Simulator(world, seed=3, odometry_noise=OdometryNoise(scale_sigma=0.04, yaw_bias_sigma=0.03))
    near = np.array(world.object("box_near").position[:2])
    ball = np.array(world.object("ball_1").position)
    start = np.array([world.robot_start.x, world.robot_start.y])
    d = (near - start) / np.linalg.norm(near - start)
    m = SemanticMap(MapConfig(particles=10, bounds=world.bounds, sensing_range=world.sensing_range), np.random.default_rng(0))
    m.annotate(ANNOTATIONS)
    rng = np.random.default_rng(1)

    def step():
        f = sim.frame()
        m.predict(sim.odom_pose, f.stamp_ns)
        m.observe(f, oracle_observations_gt(world, f, CLASSES, rng), CLASSES)

    def mass_near():
        return sum(h.weight for h in m.hypotheses() if any(
            o.class_name == "ball" and o.is_predicted and np.linalg.norm(np.subtract(o.position[:2], near)) < 0.4 for o in h.objects))

    step()
    assert mass_near() > 0.1
    for _ in _drive(sim, tuple(near - 1.6 * d), look_at=tuple(near)):
        step()
    for _ in range(3):
        step()
    # one look from one bearing leaves the slot at most 1 - p_detect (0.15) of its prior (per-bearing
    # saturation): about 0.15 / (0.15 + the other box's 0.87 + unexplored 0.78) = 0.09 of the ball's mass,
    # and none once resampling has copied the particles that put the ball in the other box
    assert mass_near() < 0.12
    for wp in world.route:
        for _ in _drive(sim, wp):
            step()
    for _ in _drive(sim, tuple(sim.true_pose.translation[:2]), look_at=tuple(ball[:2])):
        step()
    step()
    best = m.best()
    true_xy = np.asarray(sim.true_pose.translation[:2])
    believed_xy = np.asarray(sim.believed_pose.translation[:2])
    assert np.linalg.norm(believed_xy - true_xy) > 0.1  # the odometry really drifted
    # no loop closure on this route (nothing seen early is seen again), so the map lives in the
    # odometry's frame: the robot estimate follows it and the ball is where the robot can act on it
    assert np.linalg.norm(np.asarray(best.robot_pose.translation[:2]) - believed_xy) < 0.1
    ball_b = (sim.believed_pose @ sim.true_pose.inverse()).apply(ball)
    balls = [o for o in best.objects if o.class_name == "ball"]
    assert balls and min(np.linalg.norm(np.subtract(o.position, ball_b)) for o in balls) < 0.3
