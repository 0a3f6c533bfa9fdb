import math
import subprocess
import sys

import pytest

from toolkit.classes import CLASS_NAMES
from toolkit.cli import main
from toolkit.errors import WorldSpecError
from toolkit.sim.world import bundled_worlds, load_world, parse_world_text

GOOD = """\
name: tiny
environment: indoor
bounds: {min: [0, 0], max: [5, 5]}
robot_start: {x: 1.0, y: 1.0, yaw: 0.0}
obstacles:
  - {id: crate, type: box, pose: {x: 4.0, y: 4.0}, size: [0.5, 0.5, 0.5]}
objects:
  - {id: box_1, class: box, pose: {x: 3.0, y: 1.0}}
  - {id: ball_1, class: ball, inside: box_1, pose: {x: 0.0, y: 0.0}}
"""


def test_every_bundled_world_validates():
    names = bundled_worlds()
    assert {"indoor-controlled", "outdoor-exploratory"} <= set(names)
    for n in names:
        w = load_world(n)
        assert w.objects and w.route and w.tasks and w.instructions
        assert all(o.class_name in CLASS_NAMES for o in w.objects)


def test_indoor_controlled_is_the_papers_arrangement(indoor):
    assert len(indoor.objects) == 24
    assert indoor.sensing_range == 4.5
    xmin, ymin, xmax, ymax = indoor.bounds
    assert xmax - xmin == pytest.approx(8.0) and ymax - ymin == pytest.approx(8.0)
    rels = set(indoor.relations())
    boxes = [o for o in indoor.objects if o.class_name == "box"]
    assert len(boxes) == 3
    ball = next(o for o in indoor.objects if o.class_name == "ball")
    crackers = next(o for o in indoor.objects if o.class_name == "crackers_box")
    assert (ball.id, "inside", "box_ball") in rels
    assert (crackers.id, "inside", "box_crackers") in rels
    near_contents = [s for s, r, t in rels if r == "inside" and t == "box_near"]
    assert near_contents and ball.id not in near_contents
    start = (indoor.robot_start.x, indoor.robot_start.y)
    assert math.dist(start, indoor.object("box_near").position[:2]) < math.dist(start, indoor.object("box_ball").position[:2])
    assert [t.text for t in indoor.tasks] == ["retrieve the ball inside the box", "pick up the crackers box inside the box"]


def test_outdoor_exploratory(outdoor):
    assert len(outdoor.objects) == 9 and outdoor.sensing_range == 7.0
    xmin, ymin, xmax, ymax = outdoor.bounds
    assert 18 <= xmax - xmin <= 22 and 18 <= ymax - ymin <= 22
    assert ("ball_1", "inside", "box_ball") in outdoor.relations()
    assert outdoor.tasks[1].text == "go to the crackers box" and outdoor.tasks[1].behavior == "navigate"


def test_good_file_parses():
    w = parse_world_text(GOOD, "tiny.yaml")
    assert w.object("ball_1").parent == "box_1"
    assert w.object("ball_1").base_z == pytest.approx(0.02)


@pytest.mark.parametrize(
    "old, new, line, words",
    [
        ("class: ball,", "class: football,", 9, ["objects[1].class", "unknown class 'football'"]),
        ("{id: box_1, class: box,", "{id: box_1, class: laptop,", 9, ["objects[1].inside", "not a container"]),
        ("pose: {x: 4.0, y: 4.0}, size: [0.5, 0.5, 0.5]}",
         "pose: {x: 4.0, y: 4.0}, size: [0.5, 0.5, 0.5]}\n  - {id: crate2, type: box, pose: {x: 4.2, y: 4.1}, size: [0.5, 0.5, 0.5]}",
         7, ["obstacles[1]", "overlaps obstacle 'crate'"]),
        ("environment: indoor\n", "", None, ["missing required field 'environment'"]),
        ("robot_start: {x: 1.0, y: 1.0, yaw: 0.0}", "robot_start: {y: 1.0, yaw: 0.0}", 4, ["robot_start", "missing required field 'x'"]),
    ],
)
def test_malformed_files_name_field_and_line(old, new, line, words):
    text = GOOD.replace(old, new)
    assert text != GOOD
    with pytest.raises(WorldSpecError) as e:
        parse_world_text(text, "bad.yaml")
    msg = str(e.value)
    for w in words:
        assert w in msg, msg
    if line is not None:
        assert f"bad.yaml:{line}:" in msg, msg


def test_cli_validate_error_has_no_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(GOOD.replace("class: ball,", "class: football,"))
    proc = subprocess.run([sys.executable, "-m", "toolkit", "sim", "validate", str(bad)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert f"{bad}:9: objects[1].class: unknown class 'football'" in proc.stderr


def test_cli_validate_ok(capsys, tmp_path):
    f = tmp_path / "ok.yaml"
    f.write_text(GOOD)
    assert main(["sim", "validate", str(f), "indoor-controlled"]) == 0
    out = capsys.readouterr().out
    assert "ok: tiny" in out and "ok: indoor-controlled" in out


def test_docs_example_validates():
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "worlds.md").read_text()
    example = doc.split("```yaml\n", 1)[1].split("```", 1)[0]
    w = parse_world_text(example, "docs/worlds.md example")
    assert w.name == "tiny" and ("ball_1", "inside", "box_1") in w.relations() and ("mug_1", "on", "table_1") in w.relations()
