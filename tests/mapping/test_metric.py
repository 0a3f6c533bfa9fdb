import math

import numpy as np

from toolkit.mapping import MapConfig, SemanticMap
from toolkit.transforms import Transform

from maphelpers import make_frame, make_obs


def test_landmarks_correct_drifting_odometry():
    """Odometry under-reports the forward motion by 10 %; re-seeing a fixed landmark pulls the pose back."""
    cfg = MapConfig(particles=2, bounds=(-5, -5, 8, 5), obs_sigma_floor=0.0, obs_sigma_size_fraction=0.0,
                    odom_sigma_per_m=0.5, pose_sigma_per_m=0.5)
    m = SemanticMap(cfg, np.random.default_rng(0))
    rng = np.random.default_rng(2)
    box = np.array([4.0, 0.5, 0.17])
    for t in range(15):
        x_true, x_odom = 0.1 * t, 0.09 * t
        # the frame carries the robot's belief (odometry); the lifter put the box in that belief's map
        f = make_frame(x_odom, 0.0, 0.0, t * 10**8)
        z = box - np.array([x_true - x_odom, 0.0, 0.0]) + rng.normal(0, 0.005, 3)
        m.predict(Transform.from_xy_yaw(x_odom, 0.0, 0.0), f.stamp_ns)
        m.observe(f, [make_obs("box", z, sigma=0.01)], {"box"})
    est = m.robot_pose(0).translation[0]
    assert abs(est - 1.4) < 0.03 < abs(0.09 * 14 - 1.4)  # the truth, not the odometry
    assert np.linalg.norm(np.subtract(m.best().objects[0].position, box)) < 0.05


def test_pose_graph_uses_pose2_and_gtsam():
    import gtsam

    m = SemanticMap(MapConfig(particles=1, bounds=(-5, -5, 5, 5)), np.random.default_rng(0))
    m.observe(make_frame(0.0, 0.0, 0.0, 0), [make_obs("box", (2.0, 0.0, 0.17))], {"box"})
    m.observe(make_frame(0.3, 0.0, 0.1, 10**8), [make_obs("box", (2.0, 0.0, 0.17))], {"box"})
    lay = m.particles[0].layer
    assert isinstance(lay.isam, gtsam.ISAM2)
    est = lay.isam.calculateEstimate()
    p1 = est.atPose2(gtsam.symbol_shorthand.X(1))
    assert abs(p1.x() - 0.3) < 0.05 and abs(p1.theta() - 0.1) < 0.05
    assert est.atPoint2(gtsam.symbol_shorthand.L(0)).shape == (2,)
    assert math.isclose(m.robot_pose(0).translation[0], 0.3, abs_tol=0.05)
