import math

import pytest

from toolkit.errors import WorldSpecError
from toolkit.sim.camera import camera_pose_from_base, default_intrinsics
from toolkit.sim.cli import world_yaml
from toolkit.sim.generate import APPROACH, generate_world
from toolkit.sim.grid import Grid
from toolkit.sim.render import Renderer
from toolkit.sim.world import parse_world_text


@pytest.mark.parametrize("seed, template, n", [(0, "indoor", 24), (11, "indoor", 24), (2, "outdoor", 9)])
def test_generated_worlds_are_solvable(seed, template, n):
    w = generate_world(seed, template)
    assert len(w.objects) == n and w.environment == template
    rels = set(w.relations())
    assert ("ball_1", "inside", "box_ball") in rels
    assert not any(t == "box_near" and s == "ball_1" for s, _, t in rels)
    # the ball's box is out of view from the start; the nearer box is in view
    vis = Renderer(w, default_intrinsics(160, 120), noise=False).render(camera_pose_from_base(w.robot_start.transform())).visible_pixels
    assert "box_ball" not in vis and "ball_1" not in vis and vis.get("box_near", 0) > 0
    # the default route is drivable and ends beside the ball's box
    grid = Grid(w)
    pts = [(w.robot_start.x, w.robot_start.y)] + list(w.route)
    assert all(grid.line_free(a, b) for a, b in zip(pts, pts[1:]))
    box = w.object("box_ball").position
    assert math.dist(pts[-1], box[:2]) == pytest.approx(APPROACH, abs=0.02)
    assert [t.target for t in w.tasks] == ["ball_1", "crackers_1"]


def test_same_seed_same_world_and_yaml_round_trip():
    a, b, c = generate_world(5), generate_world(5), generate_world(6)
    assert a.to_dict() == b.to_dict() and a.to_dict() != c.to_dict()
    again = parse_world_text(world_yaml(a), "gen.yaml")
    assert again.objects == a.objects and again.route == a.route


def test_unknown_template():
    with pytest.raises(WorldSpecError, match="templates are indoor, outdoor, indoor-rooms"):
        generate_world(1, "lunar")


def test_generated_route_records_without_collision(tmp_path):
    from toolkit.sim.record import record_run

    w = generate_world(1, "indoor")
    s = record_run(w, tmp_path / "g.mcap", fmt="mcap", width=32, height=24, camera_hz=2.0, lidar_hz=2.0, quiet=True)
    assert s.route_completed and not s.collided


@pytest.mark.parametrize("template", ["indoor-rooms", "indoor-clutter", "outdoor-far"])
def test_the_new_families_are_solvable_and_have_their_structure(template):
    w = generate_world(0, template)
    assert w.name == f"generated-{template}-0" and w.environment == template.split("-")[0]
    rels = set(w.relations())
    assert ("ball_1", "inside", "box_ball") in rels and ("crackers_1", "inside", "box_crackers") in rels or template == "outdoor-far"
    vis = Renderer(w, default_intrinsics(160, 120), noise=False).render(camera_pose_from_base(w.robot_start.transform())).visible_pixels
    assert "box_ball" not in vis and "ball_1" not in vis and vis.get("box_near", 0) > 0
    grid = Grid(w)
    pts = [(w.robot_start.x, w.robot_start.y)] + list(w.route)
    assert all(grid.line_free(a, b) for a, b in zip(pts, pts[1:]))  # solvable: a drivable route to the ball's box
    assert math.dist(pts[-1], w.object("box_ball").position[:2]) == pytest.approx(APPROACH, abs=0.02)
    boxes = [o for o in w.objects if o.class_name == "box"]
    if template == "indoor-rooms":
        inner = [o for o in w.obstacles if o.id.startswith("wall_room_")]
        assert len(inner) in (2, 4)  # one or two dividers, each split by its doorway
        first_divider = min(o.x for o in inner)
        assert w.robot_start.x < first_divider < w.object("box_ball").position[0]
    elif template == "indoor-clutter":
        assert 4 <= len(boxes) <= 6
        low = [o for o in w.objects if o.parent is None and o.top_z < 0.30]  # below the lidar's plane
        assert len(low) >= 5
    else:
        assert 3 <= len(boxes) <= 5
        assert min(w.bounds[2] - w.bounds[0], w.bounds[3] - w.bounds[1]) >= 24.0
    assert generate_world(0, template).to_dict() == w.to_dict()
