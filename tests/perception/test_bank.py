"""Bank config loading, errors a user can cause, and running a subset of detectors."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from toolkit.errors import PerceptionError
from toolkit.perception.bank import DetectorBank, Runtime
from toolkit.perception.model import NetSpec, TinyDet, export_onnx


@pytest.fixture(scope="module")
def tiny_bank(tmp_path_factory):
    d = tmp_path_factory.mktemp("bank")
    torch.manual_seed(0)
    for name in ("ball", "box"):
        export_onnx(TinyDet(NetSpec(1, 0.5)).eval(), d / f"{name}.onnx")
    (d / "bank.yaml").write_text(
        "format: aptk-detector-bank/1\n"
        "runtime: {intra_op_threads: 1, workers: 2}\n"
        "detectors:\n"
        "  - {name: ball, type: tiny, model: ball.onnx, classes: [ball], cost_s: 0.002, threshold: 0.0}\n"
        "  - {name: box, type: tiny, model: box.onnx, classes: [box], cost_s: 0.003, threshold: 0.0}\n"
    )
    return d


def test_load_and_detect_subset(tiny_bank):
    bank = DetectorBank.load(tiny_bank / "bank.yaml")
    assert bank.names == ("ball", "box")
    assert bank.get("box").cost_s == 0.003
    rgb = np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8)
    only_ball = bank.detect(rgb, ["ball"])
    assert only_ball and {d.detector for d in only_ball} == {"ball"}
    both = bank.detect(rgb, ["ball", "box"])
    assert {d.detector for d in both} == {"ball", "box"}
    bank.set_runtime(Runtime(1, 1))  # sequential gives the same answer as the pool
    assert [d.box for d in bank.detect(rgb, ["ball", "box"])] == [d.box for d in both]
    assert all(0 <= d.box[0] <= d.box[2] <= 320 and 0 <= d.box[1] <= d.box[3] <= 240 for d in both)


def test_other_image_sizes_are_resized(tiny_bank):
    bank = DetectorBank.load(tiny_bank)
    dets = bank.detect(np.full((480, 640, 3), 128, np.uint8), ["ball"])
    assert all(d.box[2] <= 640 and d.box[3] <= 480 for d in dets)


def test_box_nms_is_a_per_detector_setting(tiny_bank, tmp_path):
    from toolkit.perception.evaluate import iou

    text = (tiny_bank / "bank.yaml").read_text().replace("threshold: 0.0}\n  - {name: box", "threshold: 0.0, nms_iou: 0.1}\n  - {name: box")
    (tmp_path / "bank.yaml").write_text(text)
    for f in ("ball.onnx", "box.onnx"):
        (tmp_path / f).write_bytes((tiny_bank / f).read_bytes())
    plain, nms = DetectorBank.load(tiny_bank / "bank.yaml"), DetectorBank.load(tmp_path / "bank.yaml")
    assert plain.get("ball").nms_iou is None and nms.get("ball").nms_iou == 0.1
    rgb = np.random.default_rng(1).integers(0, 255, (240, 320, 3), dtype=np.uint8)
    a, b = plain.get("ball").detect(rgb), nms.get("ball").detect(rgb)
    assert any(iou(x.box, y.box) >= 0.1 for i, x in enumerate(a) for y in a[i + 1:])  # untrained: boxes overlap
    assert all(iou(x.box, y.box) < 0.1 for i, x in enumerate(b) for y in b[i + 1:])
    nms.save(tmp_path / "again.yaml")
    assert "nms_iou: 0.1" in (tmp_path / "again.yaml").read_text()


def test_save_keeps_entries_and_writes_costs(tiny_bank, tmp_path):
    bank = DetectorBank.load(tiny_bank / "bank.yaml")
    bank.get("ball").cost_s = 0.0042
    bank.save(tmp_path / "copy.yaml")
    text = (tmp_path / "copy.yaml").read_text()
    assert "0.0042" in text and "ball.onnx" in text


@pytest.mark.parametrize("body, message", [
    ("format: nope\n", "format: aptk-detector-bank/1"),
    ("format: aptk-detector-bank/1\ndetectors: []\n", "non-empty list"),
    ("format: aptk-detector-bank/1\ndetectors:\n  - {name: x, model: x.onnx, classes: [unicorn]}\n", "unknown classes"),
    ("format: aptk-detector-bank/1\ndetectors:\n  - {name: x, model: x.onnx, classes: [ball], cost_s: -1}\n", "cost_s"),
    ("format: aptk-detector-bank/1\ndetectors:\n  - {name: x, type: ssd, model: x.onnx}\n", "type must be"),
    ("format: aptk-detector-bank/1\ndetectors:\n  - {name: x, model: x.onnx, classes: [ball]}\n"
     "  - {name: x, model: y.onnx, classes: [box]}\n", "duplicate"),
    ("a: [\n", "not valid YAML"),
    ("format: aptk-detector-bank/1\ndetectors:\n  - {name: x, model: x.onnx, classes: [ball], nms_iou: 1.5}\n", "nms_iou"),
    ("format: aptk-detector-bank/1\ndetectors:\n  - {name: x, model: x.onnx, classes: [ball], nms_iou: yes}\n", "nms_iou"),
])
def test_bad_bank_files_name_the_problem(tmp_path, body, message):
    (tmp_path / "bank.yaml").write_text(body)
    with pytest.raises(PerceptionError, match=message):
        DetectorBank.load(tmp_path / "bank.yaml")


def test_missing_bank_and_model_and_detector(tmp_path, tiny_bank):
    with pytest.raises(PerceptionError, match="not found"):
        DetectorBank.load(tmp_path / "none.yaml")
    (tmp_path / "bank.yaml").write_text("format: aptk-detector-bank/1\ndetectors:\n  - {name: x, model: gone.onnx, classes: [ball]}\n")
    bank = DetectorBank.load(tmp_path / "bank.yaml")
    with pytest.raises(PerceptionError, match="gone.onnx not found"):
        bank.detect(np.zeros((240, 320, 3), np.uint8), ["x"])
    with pytest.raises(PerceptionError, match="no detector 'drill'"):
        DetectorBank.load(tiny_bank).detect(np.zeros((240, 320, 3), np.uint8), ["drill"])
    with pytest.raises(PerceptionError, match="uint8 RGB"):
        DetectorBank.load(tiny_bank).detect(np.zeros((240, 320), np.float32), ["ball"])


def test_profile_measures_costs_and_picks_a_runtime(tiny_bank, tmp_path):
    import shutil

    from toolkit.perception.profile import candidate_runtimes, profile_bank

    for f in tiny_bank.iterdir():
        shutil.copy(f, tmp_path / f.name)
    bank = DetectorBank.load(tmp_path / "bank.yaml")
    images = [np.random.default_rng(i).integers(0, 255, (240, 320, 3), dtype=np.uint8) for i in range(2)]
    res = profile_bank(bank, images, repeats=1, log=lambda *a: None)
    assert set(res["costs_s"]) == {"ball", "box"} and all(v > 0 for v in res["costs_s"].values())
    assert Runtime(**res["runtime"]) in candidate_runtimes()
    bank.save()
    again = DetectorBank.load(tmp_path / "bank.yaml")
    assert again.get("ball").cost_s == pytest.approx(res["costs_s"]["ball"], abs=1e-6)
    assert again.runtime == Runtime(**res["runtime"])
