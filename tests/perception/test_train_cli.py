"""The smoke training config end to end: render, pretrain, fine-tune, export, bank.yaml, CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from toolkit.cli import main
from toolkit.perception import data as D
from toolkit.perception.bank import DetectorBank
from toolkit.perception.train import SMOKE_CONFIG, train_bank


@pytest.fixture(scope="module")
def smoke_bank(tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke-bank")
    res = train_bank(out, ["ball", "box"], general=True, cfg=SMOKE_CONFIG, train_spec=D.SMOKE, quiet=True,
                     command="aptk perception train --smoke", log=lambda *a: None)
    return out, res


def test_smoke_training_writes_models_metadata_and_bank(smoke_bank):
    out, res = smoke_bank
    assert [r.name for r in res] == ["ball", "box", "general"]
    bank = DetectorBank.load(out / "bank.yaml")
    assert bank.names == ("ball", "box", "general")
    assert "box" not in bank.get("general").classes and "ball" in bank.get("general").classes
    meta = json.loads((out / "ball.json").read_text())
    assert meta["training"]["seed"] == res[0].seed
    assert meta["training"]["data"]["version"] == D.SMOKE.version()
    assert meta["command"] == "aptk perception train --smoke"
    rgb = np.zeros((240, 320, 3), np.uint8)
    for d in bank.detect(rgb, bank.names):
        assert d.detector in bank.names and 0.3 <= d.score <= 1.0


def test_training_is_reproducible_from_seeds(smoke_bank, tmp_path):
    out, _ = smoke_bank
    train_bank(tmp_path, ["ball"], general=False, cfg=SMOKE_CONFIG, train_spec=D.SMOKE, quiet=True, log=lambda *a: None)
    assert (tmp_path / "ball.onnx").read_bytes() == (out / "ball.onnx").read_bytes()


def test_unknown_class_is_a_clear_error(tmp_path):
    from toolkit.errors import PerceptionError

    with pytest.raises(PerceptionError, match="unknown classes"):
        train_bank(tmp_path, ["unicorn"], cfg=SMOKE_CONFIG, train_spec=D.SMOKE, quiet=True)


def test_cli_detect_on_a_simulated_view_selects_and_lifts(smoke_bank, capsys):
    out, _ = smoke_bank
    rc = main(["perception", "detect", "--bank", str(out / "bank.yaml"), "--world", "indoor-controlled",
               "--classes", "ball", "box", "drill", "--json"])
    assert rc == 0
    r = json.loads(capsys.readouterr().out)
    assert r["detectors"] == ["ball", "box"] and r["uncovered"] == ["drill"]
    assert all(d["detector"] in ("ball", "box") for d in r["detections"])


def test_cli_eval_json_on_the_smoke_set(smoke_bank, capsys):
    out, _ = smoke_bank
    rc = main(["perception", "eval", "--bank", str(out / "bank.yaml"), "--smoke", "--json"])
    assert rc == 0
    r = json.loads(capsys.readouterr().out)
    assert set(r["classes"]) == {"ball", "box", "bottle", "mug", "bowl", "banana", "apple", "chair", "plant",
                                 "table", "laptop", "backpack", "book"}
    assert r["classes"]["box"]["detector"] == "box"
    assert "within_3m" in r["centroid_error_truth_boxes"] and "general" in r["multi_class"]
    for v in r["classes"].values():
        assert v["count"] >= 0 and (v["ap50"] is None or 0.0 <= v["ap50"] <= 1.0)


def test_cli_errors_without_traceback(tmp_path, capsys):
    rc = main(["perception", "detect", "--bank", str(tmp_path / "nope.yaml"), "--image", str(tmp_path / "x.png")])
    assert rc == 2
    assert "not found" in capsys.readouterr().err
