import math

import numpy as np
import pytest

from toolkit.sim.camera import camera_in_base, laser_in_base, static_tf_chain
from toolkit.sim.lidar import BEAMS, Lidar
from toolkit.sim.simulator import Simulator
from toolkit.sim.world import parse_world_text
from toolkit.transforms import Transform

OPEN = """\
name: open
environment: indoor
bounds: {min: [0, 0], max: [12, 6]}
robot_start: {x: 2.0, y: 3.0, yaw: 0.0}
obstacles:
  - {id: east, type: wall, from: [10, 0], to: [10, 6], thickness: 0.1, height: 1.5}
objects:
  - {id: barrel_1, class: barrel, pose: {x: 2.42, y: 5.0}}
"""


@pytest.fixture()
def world():
    return parse_world_text(OPEN, "open.yaml")


def test_static_chain_composes_to_camera_in_base():
    chain = static_tf_chain()
    frames = [c for _, c, _ in chain]
    assert frames == ["ur5_base_link", "ur5_tool0", "camera_link", "camera_color_optical_frame", "laser"]
    parent = {c: (p, t) for p, c, t in chain}
    pose, f = Transform(), "camera_color_optical_frame"
    while f != "base_link":
        p, t = parent[f]
        pose, f = t @ pose, p
    assert np.allclose(pose.matrix(), camera_in_base().matrix(), atol=1e-12)
    # looks ahead and down: the optical axis points forward and about 30 degrees below the horizon
    z = camera_in_base().matrix()[:3, 2]
    assert z[0] > 0.8 and math.degrees(math.asin(-z[2])) == pytest.approx(30.0, abs=1.0)
    assert parent["laser"][1] == laser_in_base()


def test_limits_and_unicycle(world):
    s = Simulator(world, noise=False)
    assert s.advance(5.0, 0.0, 1.0)  # clamped to 1 m/s
    assert s.true_pose.translation[0] == pytest.approx(3.0)
    s.advance(0.0, 10.0, 0.5)  # clamped to 2 rad/s
    assert s.true_pose.yaw == pytest.approx(1.0)
    assert s.clock_ns == 1_500_000_000
    s2 = Simulator(world, noise=False)
    s2.advance(0.5, 0.5, math.pi)  # a quarter circle of radius 1, to the left
    x, y, _ = s2.true_pose.translation
    assert (x, y) == pytest.approx((3.0, 4.0), abs=1e-9)
    assert s2.true_pose.yaw == pytest.approx(math.pi / 2)


def test_collision_stops_motion(world):
    s = Simulator(world, noise=False)
    for _ in range(200):
        s.advance(1.0, 0.0, 0.1)
    assert s.collided
    x = s.true_pose.translation[0]
    assert 9.95 - 0.5 - 0.06 < x < 9.95 - 0.495  # stopped just before the wall, front bumper ahead of base_link
    assert s.advance(-0.5, 0.0, 0.5)  # backing away is still possible
    assert not s.collided


def test_odometry_drifts_with_noise_and_is_exact_without(world):
    exact = Simulator(world, noise=False)
    a, b = Simulator(world, seed=1), Simulator(world, seed=1)
    c = Simulator(world, seed=2)
    for sim in (exact, a, b, c):
        for _ in range(60):
            sim.advance(0.8, 0.3, 0.1)
    assert np.allclose(exact.believed_pose.matrix(), exact.true_pose.matrix(), atol=1e-9)
    err = np.linalg.norm(np.subtract(a.believed_pose.translation, a.true_pose.translation))
    assert 1e-3 < err < 0.1 * a.distance_m
    assert a.odom_pose == b.odom_pose and a.odom_pose != c.odom_pose
    # map <- odom closes the loop: map <- odom <- base_link is the truth
    assert np.allclose((a.map_to_odom @ a.odom_pose).matrix(), a.true_pose.matrix(), atol=1e-9)


def test_frame_carries_belief_truth_and_scan(world):
    s = Simulator(world, seed=3, width=160, height=120)
    s.advance(0.5, 0.2, 1.0)
    f = s.frame(index=7)
    assert f.stamp_ns == s.clock_ns and f.index == 7
    assert f.rgb.shape == (120, 160, 3) and f.depth.shape == (120, 160)
    assert np.allclose(f.base_pose.matrix(), s.believed_pose.matrix())
    assert np.allclose(f.camera_pose.matrix(), (s.believed_pose @ camera_in_base()).matrix())
    assert f.ground_truth["robot_pose"] == pytest.approx(s.true_pose.as_pose7())
    assert f.ground_truth["stamp_ns"] == f.stamp_ns
    assert f.scan is not None and f.scan.stamp_ns == f.stamp_ns and len(f.scan.ranges) == BEAMS


def test_lidar_range_to_wall(world):
    lidar = Lidar(world, noise=False)
    scan = lidar.scan(Transform.from_xy_yaw(2.0, 3.0, 0.0), 0)
    assert scan.angle_increment == pytest.approx(math.radians(0.25))
    assert scan.angle_min == pytest.approx(-math.radians(135))
    mid = scan.ranges[BEAMS // 2]  # straight ahead from the laser 0.42 m ahead of base_link
    assert mid == pytest.approx(9.95 - 2.42, abs=1e-3)
    left = scan.ranges[BEAMS // 2 + 360]  # +90 degrees: the barrel at y = 5 (radius 0.275)
    assert left == pytest.approx(2.0 - 0.275, abs=0.02)
    noisy = Lidar(world, seed=1).scan(Transform.from_xy_yaw(2.0, 3.0, 0.0), 0)
    d = noisy.ranges[500:580] - scan.ranges[500:580]
    assert 0.003 < d.std() < 0.03


def test_a_taken_object_is_seen_no_more(world):
    """The arm took the barrel: the lidar beam that hit it reaches the wall behind, the camera shows
    the floor where it stood, and its truth row says where it went; other objects stay."""
    s = Simulator(world, seed=0, width=160, height=120, noise=False)
    s._true = [2.42, 3.0, math.pi / 2]  # facing the barrel at y = 5, 2 m ahead
    left_before = s.scan().ranges[BEAMS // 2]
    ids_before = s.render().object_ids
    assert (ids_before == 0).sum() > 100  # the barrel fills part of the view
    assert s.take("barrel_1") and s.taken == ["barrel_1"]
    assert not s.take("barrel_1") and not s.take("no_such_object")
    assert s.scan().ranges[BEAMS // 2] > left_before + 0.3  # the beam goes on past where the barrel was
    assert (s.render().object_ids == 0).sum() == 0
    assert s.world.object("barrel_1").position[2] < 0  # under the floor, its index kept
    assert not s.collides(2.42, 5.0, 0.0)  # and the body no longer hits it where it stood
