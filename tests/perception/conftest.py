from __future__ import annotations


import pytest

from toolkit.messages import Detection, Frame
from toolkit.sim.world import parse_world
from toolkit.transforms import Transform
from toolkit.yamlpos import Located


def make_world(objects, name="perception-test"):
    d = {"name": name, "environment": "indoor", "bounds": {"min": [-6, -6], "max": [6, 6]},
         "robot_start": {"x": 0.0, "y": 0.0}, "objects": objects}
    return parse_world(Located(d, {}, f"<{name}>"))


@pytest.fixture(scope="session", autouse=True)
def perception_cache(tmp_path_factory):
    """Every rendered set, pretraining and raw-output cache these tests make goes to a temporary
    folder, never the checkout's ``.aptk-cache`` (whose sets the real bank is trained and evaluated on).
    APTK_CACHE is set too, for worker processes that import the module afresh."""
    from toolkit.perception import data as D
    from toolkit.resources import CACHE_ENV

    root = tmp_path_factory.mktemp("aptk-cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(CACHE_ENV, str(root))
        mp.setattr(D, "CACHE", root / "perception")
        yield root / "perception"


@pytest.fixture(scope="session")
def ball_in_box_world():
    return make_world([
        {"id": "box_1", "class": "box", "pose": {"x": 2.6, "y": 0.0, "yaw": 0.3}},
        {"id": "ball_1", "class": "ball", "inside": "box_1", "pose": {"x": 0.05, "y": 0.02}},
        {"id": "mug_1", "class": "mug", "pose": {"x": 3.3, "y": 0.7}},
        {"id": "chair_1", "class": "chair", "pose": {"x": 3.8, "y": -1.2, "yaw": 2.0}},
    ])


@pytest.fixture(scope="session")
def ball_and_can_in_boxes_world():
    return make_world([
        {"id": "box_1", "class": "box", "pose": {"x": 2.0, "y": 0.4}},
        {"id": "ball_1", "class": "ball", "inside": "box_1", "pose": {"x": 0.0, "y": 0.0}},
        {"id": "box_2", "class": "box", "pose": {"x": 2.0, "y": -0.4}},
        {"id": "can_1", "class": "can", "inside": "box_2", "pose": {"x": 0.0, "y": 0.0}},
    ])


def render_frame(world, x, y, yaw, noise=False):
    from toolkit.sim.camera import camera_in_base, default_intrinsics
    from toolkit.sim.render import Renderer

    base = Transform.from_xy_yaw(x, y, yaw)
    cam = base @ camera_in_base()
    k = default_intrinsics()
    res = Renderer(world, k, seed=0, noise=noise).render(cam)
    return Frame(123, k, cam, base, res.rgb, res.depth), res


def truth_detections(world, res, min_pixels=50):
    return [Detection(world.by_id[i].class_name, tuple(float(v) for v in b), 1.0, "truth")
            for i, b in res.boxes.items() if res.visible_pixels[i] >= min_pixels]


@pytest.fixture(scope="session")
def render():
    return render_frame


@pytest.fixture(scope="session")
def truth():
    return truth_detections
