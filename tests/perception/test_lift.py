"""2D -> 3D: centroids from rendered depth land on the objects, covariance grows with range."""

from __future__ import annotations

import numpy as np
import pytest

from toolkit.errors import PerceptionError
from toolkit.messages import Detection, Frame
from toolkit.perception.lift import Lifter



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
