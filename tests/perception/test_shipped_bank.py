"""The committed bank: covers the catalogue, AP picks the two detectors, finds the ball in its box."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from toolkit.classes import CLASS_NAMES
from toolkit.perception.bank import DEFAULT_BANK, DetectorBank
from toolkit.perception.evaluate import iou
from toolkit.perception.lift import Lifter
from toolkit.perception.select import select_detectors
from toolkit.sim.world import load_world

pytestmark = pytest.mark.skipif(not DEFAULT_BANK.is_file(), reason="no trained bank in models/detectors")


@pytest.fixture(scope="module")
def bank():
    return DetectorBank.load()


def test_bank_covers_every_class_with_measured_costs_and_metadata(bank):
    assert bank.classes == frozenset(CLASS_NAMES)
    assert len(bank.names) == 21 and "general" in bank.names
    for d in bank.detectors:
        assert d.cost_s > 0
        meta = json.loads(d.model_path.with_suffix(".json").read_text())
        assert meta["classes"] == list(d.classes)
        assert {"seed", "steps", "data"} <= set(meta["training"]) and meta["command"].startswith("aptk perception train")


def test_ap_selection_for_retrieve_the_ball_inside_the_box(bank):
    s = select_detectors(bank, ["ball", "box"])
    assert s.detectors == ("ball", "box") and not s.uncovered
    assert s.cost_s < sum(d.cost_s for d in bank.detectors) / 5


def test_ball_inside_its_box_is_detected_and_lifted_when_seen_into(bank, render):
    world = load_world("indoor-controlled")
    frame, res = render(world, 6.6, 5.2, math.pi / 2, noise=True)
    assert "ball_1" in res.boxes
    dets = bank.detect(frame.rgb, ["ball", "box"])
    ball = [d for d in dets if d.class_name == "ball" and iou(d.box, res.boxes["ball_1"]) >= 0.5]
    box = [d for d in dets if d.class_name == "box" and iou(d.box, res.boxes["box_ball"]) >= 0.5]
    assert ball and box
    obs = Lifter().lift(frame, ball)
    assert obs and np.linalg.norm(obs[0].centroid - np.array(world.by_id["ball_1"].position)) < 0.1


def test_cli_detect_prints_where_the_ball_is_and_how_surely(capsys):
    from toolkit.cli import main

    rc = main(["perception", "detect", "--world", "indoor-controlled", "--pose", "6.6", "5.2", "1.5708",
               "--classes", "ball", "box"])
    assert rc == 0
    ball = next(line for line in capsys.readouterr().out.splitlines() if line.strip().startswith("ball"))
    # lifted into the map next to the true ball (6.6, 6.9) and believed real (score and width)
    x, y, _ = (float(v) for v in ball.split("map (")[1].split(")")[0].split(","))
    assert math.hypot(x - 6.6, y - 6.9) < 0.15
    assert float(ball.split("P(real)")[1]) > 0.8
