import numpy as np
import pytest

from toolkit.classes import CLASS_NAMES
from toolkit.sim.camera import camera_in_base, camera_pose_from_base, default_intrinsics
from toolkit.sim.render import Renderer
from toolkit.sim.world import parse_world_text
from toolkit.transforms import Transform, matrix_to_quat

# optical frame (z forward, x right, y down) looking along map +x, level
LEVEL_X = matrix_to_quat(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))

ROOM = """\
name: geometry
environment: indoor
bounds: {min: [0, 0], max: [10, 5]}
robot_start: {x: 0.8, y: 1.0}
obstacles:
  - {id: east, type: wall, from: [10, 0], to: [10, 5], thickness: 0.1, height: 2.0}
  - {id: crate, type: box, pose: {x: 3.0, y: 4.0}, size: [0.4, 0.6, 1.0]}
objects:
  - {id: box_1, class: box, pose: {x: 5.0, y: 1.5}, size: [0.6, 0.5, 0.3]}
  - {id: ball_1, class: ball, inside: box_1, pose: {x: 0.0, y: 0.0}}
"""


@pytest.fixture(scope="module")
def room():
    return parse_world_text(ROOM, "room.yaml")


def test_intrinsics_are_d435_scaled():
    k = default_intrinsics()
    assert (k.width, k.height) == (320, 240)
    assert k.fx == pytest.approx(307.5) and k.cx == pytest.approx(160.0)
    assert default_intrinsics(640, 480).fx == pytest.approx(615.0)


def test_depth_to_wall_within_1cm(room):
    r = Renderer(room, noise=False, max_range=20.0)
    res = r.render(Transform((6.0, 2.5, 0.75), LEVEL_X))
    center = res.depth[120, 160]
    # the wall's near face is at x = 10 - 0.05: every pixel on it (above the floor) has z-depth 3.95
    assert abs(center - 3.95) < 0.01
    band = res.depth[40:110]
    assert np.all(np.abs(band - 3.95) < 0.01)


def test_depth_to_box_face_within_1cm(room):
    r = Renderer(room, noise=False)
    # level camera 1.5 m before the crate's west face (x = 2.8), at its centre height
    res = r.render(Transform((1.3, 4.0, 0.5), LEVEL_X))
    assert abs(res.depth[120, 160] - 1.5) < 0.01
    # and the open box's outer wall (x = 4.7) from 2 m, below its rim
    res = r.render(Transform((2.7, 1.5, 0.15), LEVEL_X))
    assert abs(res.depth[120, 160] - 2.0) < 0.01
    assert room.objects[res.object_ids[120, 160]].id == "box_1"


def _robot_view(dist_m: float) -> Transform:
    """The robot's own camera (the fixed arm pose) whose optical centre is dist_m before the ball."""
    off = camera_in_base().translation[0]
    return camera_pose_from_base(Transform.from_xy_yaw(5.0 - dist_m - off, 1.5, 0.0))


def test_ball_inside_box_hidden_from_far_visible_from_beside(room):
    r = Renderer(room, noise=False)
    assert camera_in_base().translation[2] == pytest.approx(1.28, abs=0.05)
    far = r.render(_robot_view(4.0))
    assert far.visible_pixels.get("box_1", 0) > 100
    assert "ball_1" not in far.visible_pixels  # occluded by the box's near wall: geometry, not a rule
    near = r.render(_robot_view(1.2))
    assert near.visible_pixels.get("ball_1", 0) > 50


def test_boxes_and_counts_match_id_image(room):
    r = Renderer(room, noise=True)
    res = r.render(_robot_view(1.2))
    for i, o in enumerate(room.objects):
        mask = res.object_ids == i
        if not mask.any():
            assert o.id not in res.boxes
            continue
        ys, xs = np.nonzero(mask)
        assert res.boxes[o.id] == (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)
        assert res.visible_pixels[o.id] == mask.sum()
    assert res.rgb.dtype == np.uint8 and res.rgb.shape == (240, 320, 3)
    assert res.depth.dtype == np.float32 and res.object_ids.dtype == np.int32


def test_depth_noise_grows_with_range_and_range_cuts_off(room):
    r = Renderer(room, seed=1, noise=True, max_range=20.0)
    errs = []
    for x in (8.5, 6.0):  # 1.45 m and 3.95 m from the wall
        res = r.render(Transform((x, 2.5, 0.75), LEVEL_X))
        d = res.depth[60:180, 80:240]
        d = d[d > 0]
        errs.append(float(np.std(d - (9.95 - x))))
    assert errs[1] > 2 * errs[0]
    cut = Renderer(room, noise=False, max_range=3.0).render(Transform((6.0, 2.5, 0.75), LEVEL_X))
    assert cut.depth[120, 160] == 0.0  # the wall at 3.95 m is beyond the cut-off


def test_same_seed_same_pixels(room):
    pose = _robot_view(2.0)
    a = Renderer(room, seed=5).render(pose)
    b = Renderer(room, seed=5).render(pose)
    c = Renderer(room, seed=6).render(pose)
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth, b.depth)
    assert not np.array_equal(a.rgb, c.rgb)


def test_lighting_scales_brightness(room):
    r = Renderer(room, noise=False)
    pose = _robot_view(2.0)
    assert r.render(pose, lighting=0.6).rgb.mean() < 0.8 * r.render(pose, lighting=1.0).rgb.mean()


def test_every_class_renders_and_looks_different():
    lines = ["name: gallery", "environment: indoor", "bounds: {min: [0, 0], max: [60, 4]}", "robot_start: {x: 0.8, y: 2.0}", "objects:"]
    for i, c in enumerate(CLASS_NAMES):
        lines.append(f"  - {{id: o{i}, class: {c}, pose: {{x: {3 + 2.5 * i}, y: 2.0, yaw: 0.5}}}}")
    w = parse_world_text("\n".join(lines) + "\n", "gallery.yaml")
    r = Renderer(w, default_intrinsics(160, 120), noise=False)
    means = []
    for i, c in enumerate(CLASS_NAMES):
        o = w.objects[i]
        # camera 1.2 m before the object, level with its centre
        res = r.render(Transform((o.position[0] - 1.2, 2.0, max(o.position[2], 0.1)), LEVEL_X))
        mask = res.object_ids == i
        assert mask.sum() > 30, c
        means.append(res.rgb[mask].reshape(-1, 3).mean(0))
    means = np.array(means)
    # appearance differs between classes: no two share the same mean colour
    d = np.linalg.norm(means[:, None] - means[None], axis=2) + np.eye(len(means)) * 1e3
    assert d.min() > 1.0
