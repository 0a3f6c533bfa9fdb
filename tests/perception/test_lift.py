"""2D -> 3D: centroids from rendered depth land on the objects, covariance grows with range."""

from __future__ import annotations

import numpy as np
import pytest

from toolkit.errors import PerceptionError
from toolkit.messages import Detection, Frame
from toolkit.perception.lift import Lifter, log_width_ratio



def by_class(obs):
    return {o.class_name: o for o in obs}


def test_ball_inside_box_and_box_are_separated(ball_in_box_world, render, truth):
    w = ball_in_box_world
    frame, res = render(w, 1.2, 0.0, 0.0, noise=True)
    assert "ball_1" in res.boxes  # the camera sees into the box
    obs = by_class(Lifter().lift(frame, truth(w, res)))
    ball, box = obs["ball"], obs["box"]
    assert np.linalg.norm(ball.centroid - np.array(w.by_id["ball_1"].position)) < 0.05
    assert np.linalg.norm(box.centroid - np.array(w.by_id["box_1"].position)) < 0.15
    # the ball's extent is its own, not the box floor's
    assert ball.extent.max() < 0.25
    assert ball.detection is not None and ball.num_points > 10
    assert ball.stamp_ns == 123
    assert np.allclose(ball.camera_position, frame.camera_pose.translation)


def test_covariance_grows_with_range(ball_in_box_world, render, truth):
    w = ball_in_box_world
    lifter = Lifter()
    near_f, near_r = render(w, 0.9, 0.0, 0.0)
    far_f, far_r = render(w, -0.6, 0.0, 0.0)
    near = by_class(lifter.lift(near_f, truth(w, near_r)))["mug"]
    far = by_class(lifter.lift(far_f, truth(w, far_r)))["mug"]
    assert far.range_m > near.range_m + 1.0
    assert np.trace(far.covariance) > np.trace(near.covariance)
    assert np.all(np.linalg.eigvalsh(far.covariance) > 0)
    for o in (near, far):
        assert np.linalg.norm(o.centroid - np.array(w.by_id["mug_1"].position)) < 0.1


def test_detections_without_depth_or_beyond_range_are_dropped(ball_in_box_world, render, truth):
    w = ball_in_box_world
    frame, res = render(w, 1.2, 0.0, 0.0)
    empty = Frame(0, frame.intrinsics, frame.camera_pose, frame.base_pose, frame.rgb, np.zeros_like(frame.depth))
    dets = truth(w, res)
    assert Lifter().lift(empty, dets) == []
    assert [o for o in Lifter(max_range=1.0).lift(frame, dets) if o.class_name in ("chair", "mug")] == []


def test_depth_shape_must_match_intrinsics(ball_in_box_world, render, truth):
    frame, res = render(ball_in_box_world, 1.2, 0.0, 0.0)
    bad = Frame(0, frame.intrinsics, frame.camera_pose, frame.base_pose, frame.rgb, np.zeros((10, 10), np.float32))
    with pytest.raises(PerceptionError, match="depth image shape"):
        Lifter().lift(bad, [Detection("ball", (0, 0, 5, 5), 1.0)])


def test_width_at_depth_tells_a_ball_from_a_can_in_a_box(ball_and_can_in_boxes_world, render):
    w = ball_and_can_in_boxes_world
    frame, res = render(w, 0.5, 0.0, 0.0)
    k = frame.intrinsics
    ball = Detection("ball", tuple(float(v) for v in res.boxes["ball_1"]), 0.8, "ball", 0.9, 1.0)
    can_as_ball = Detection("ball", tuple(float(v) for v in res.boxes["can_1"]), 0.8, "ball", 0.9, 1.0)
    r_ball, r_can = log_width_ratio(ball, frame.depth, k), log_width_ratio(can_as_ball, frame.depth, k)
    assert abs(r_ball) < 0.2  # the ball's box is a ball's width at its depth
    assert r_can < -0.35  # a can is narrower than a ball
    cut = Detection("ball", (0.0, 10.0, 20.0, 30.0), 0.8, "ball", 0.9, 1.0)
    assert log_width_ratio(cut, frame.depth, k) is None  # cut by the left edge: no width
    x0, _, x1, _ = ball.box
    h = frame.depth.shape[0]
    assert log_width_ratio(Detection("ball", (x0, h - 4.0, x1, h - 1.0), 0.8), frame.depth, k) is None  # a sliver at the bottom
    tall = Detection("ball", (x0, h - 1.0 - (x1 - x0), x1, h - 1.0), 0.8)  # cut at the bottom, as tall as wide
    assert log_width_ratio(tall, frame.depth, k) is not None
    # the lifter adds the size evidence to the detection's P(real) and evidence
    lifted = Lifter(size_evidence=lambda d, r: -2.0 if r < -0.35 else 1.0).lift(frame, [ball, can_as_ball])
    by_box = {o.detection.box: o.detection for o in lifted}
    assert by_box[ball.box].evidence == pytest.approx(2.0) and by_box[ball.box].p_true > 0.9
    assert by_box[can_as_ball.box].evidence == pytest.approx(-1.0) and by_box[can_as_ball.box].p_true < 0.6


def test_support_plane_finds_the_floor_under_an_object_and_is_repeatable():
    from toolkit.perception.lift import support_plane

    rng = np.random.default_rng(3)
    floor = np.c_[rng.uniform(0, 0.4, (300, 2)), 0.1 + rng.normal(0, 0.002, 300)]
    ball = 0.06 * rng.normal(size=(120, 3))
    ball = ball / np.linalg.norm(ball, axis=1, keepdims=True) * 0.06 + (0.2, 0.2, 0.16)
    pts = np.concatenate([floor, ball])
    a, b, c, d, inl = support_plane(pts, 0.008)
    assert abs(c) > 0.99 and -d / c == pytest.approx(0.1, abs=0.003)
    assert np.count_nonzero(inl < 300) > 290 and np.count_nonzero(inl >= 300) < 10  # the floor, not the ball
    again = support_plane(pts, 0.008)
    assert again[:4] == (a, b, c, d) and np.array_equal(again[4], inl)


def test_lifting_is_a_function_of_its_input(ball_in_box_world, render, truth):
    w = ball_in_box_world
    frame, res = render(w, 1.2, 0.0, 0.0, noise=True)
    dets = truth(w, res)
    first = Lifter().lift(frame, dets)
    other, _ = render(w, 0.6, 0.3, 0.2, noise=True)
    Lifter().lift(other, truth(w, _))  # other lifts in between change nothing
    second = Lifter().lift(frame, dets)
    assert [o.centroid.tolist() for o in first] == [o.centroid.tolist() for o in second]
