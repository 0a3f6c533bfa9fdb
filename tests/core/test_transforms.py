import math

import numpy as np
import pytest

from toolkit.transforms import Transform, matrix_to_quat, quat_from_rpy, quat_to_matrix, slerp, wrap_angle


def random_transform(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return Transform(tuple(rng.normal(size=3)), tuple(q))


def test_compose_and_inverse_round_trip():
    rng = np.random.default_rng(1)
    for _ in range(50):
        a = random_transform(rng)
        ident = a @ a.inverse()
        np.testing.assert_allclose(ident.matrix(), np.eye(4), atol=1e-9)


def test_apply_matches_matrix():
    rng = np.random.default_rng(2)
    a = random_transform(rng)
    pts = rng.normal(size=(10, 3))
    hom = np.c_[pts, np.ones(10)] @ a.matrix().T
    np.testing.assert_allclose(a.apply(pts), hom[:, :3], atol=1e-12)


def test_quaternion_matrix_round_trip_all_branches():
    for rpy in [(0, 0, 0), (math.pi, 0, 0), (0, math.pi, 0), (0, 0, math.pi), (0.3, -1.2, 2.9), (-2.0, 0.1, -0.4)]:
        q = quat_from_rpy(*rpy)
        q2 = matrix_to_quat(quat_to_matrix(q))
        np.testing.assert_allclose(quat_to_matrix(q2), quat_to_matrix(q), atol=1e-9)


def test_yaw_and_xy_yaw():
    t = Transform.from_xy_yaw(1.0, 2.0, 2.5)
    assert t.yaw == pytest.approx(2.5)
    np.testing.assert_allclose(t.apply([1.0, 0.0, 0.0]), [1 + math.cos(2.5), 2 + math.sin(2.5), 0.0])


def test_interpolate_midpoint():
    a = Transform.from_xy_yaw(0, 0, 0)
    b = Transform.from_xy_yaw(2, 0, 1.0)
    m = a.interpolate(b, 0.5)
    assert m.translation[0] == pytest.approx(1.0)
    assert m.yaw == pytest.approx(0.5)
    q = slerp(a.rotation, b.rotation, 0.0)
    np.testing.assert_allclose(q, a.rotation, atol=1e-12)


def test_pose7_round_trip_and_wrap():
    t = Transform.from_xy_yaw(1, 2, 0.7, 0.3)
    assert Transform.from_pose7(t.as_pose7()) == t
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)
    with pytest.raises(ValueError):
        quat_to_matrix((0, 0, 0, 0))
