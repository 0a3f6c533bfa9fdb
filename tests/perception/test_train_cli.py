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


def test_smoke_training_writes_models_metadata_and_bank(smoke_bank, perception_cache):
    out, res = smoke_bank
    # the rendered set and the pretraining went to the tests' cache, not the checkout's
    assert (perception_cache / f"smoke-{D.SMOKE.version()}").is_dir()
    assert list(perception_cache.glob("pretrain-*.safetensors"))
    assert D.CACHE == perception_cache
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


def test_general_among_the_classes_trains_the_multi_class_detector_alone(smoke_bank, tmp_path):
    out, _ = smoke_bank
    res = train_bank(tmp_path, ["general"], general=False, cfg=SMOKE_CONFIG, train_spec=D.SMOKE, quiet=True,
                     log=lambda *a: None)
    assert [r.name for r in res] == ["general"]
    assert (tmp_path / "general.onnx").read_bytes() == (out / "general.onnx").read_bytes()
    assert DetectorBank.load(tmp_path / "bank.yaml").names == ("general",)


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
    rt = r["indoor_route"]  # the route's false positives, and which detectors they come from
    assert set(rt["false_positives_by_detector"]) <= {"ball", "box", "general"}
    assert sum(rt["false_positives_by_detector"].values()) == round(rt["false_positives_per_frame"] * rt["frames"])
    for v in r["classes"].values():
        assert v["count"] >= 0 and (v["ap50"] is None or 0.0 <= v["ap50"] <= 1.0)


def test_cli_errors_without_traceback(tmp_path, capsys):
    rc = main(["perception", "detect", "--bank", str(tmp_path / "nope.yaml"), "--image", str(tmp_path / "x.png")])
    assert rc == 2
    assert "not found" in capsys.readouterr().err


def test_half_resolution_and_wider_detectors_train_export_and_detect_in_full_image_pixels(tmp_path):
    from dataclasses import replace

    cfg = replace(SMOKE_CONFIG, overrides=(("box", 4, 0.3, 1.0, 4.0, 30, (("input_scale", 0.5), ("width", 1.5))),))
    train_bank(tmp_path, ["box"], general=False, cfg=cfg, train_spec=D.SMOKE, quiet=True, log=lambda *a: None)
    meta = json.loads((tmp_path / "box.json").read_text())
    assert meta["input"]["width"] == 160 and meta["input"]["height"] == 120
    assert meta["architecture"]["width"] == 1.5 and meta["training"]["sampling"]["input_scale"] == 0.5
    det = DetectorBank.load(tmp_path / "bank.yaml").get("box")
    assert det.input_size() == (160, 120)
    ds = D.build(D.SMOKE, quiet=True)
    for i in range(3):
        for _, s, b in det.raw(np.asarray(ds.images[i]), threshold=0.0):
            assert 0 <= b[0] <= b[2] <= 320 and 0 <= b[1] <= b[3] <= 240  # mapped back to the 320x240 frame


def test_half_resolution_sampler_sees_whole_images_at_half_size():
    from toolkit.perception.model import encode_targets
    from toolkit.perception.train import SAMPLE_H, SAMPLE_W, Sampler

    ds = D.build(D.SMOKE, quiet=True)
    s = Sampler(ds, ["box"], np.random.default_rng(0), zoom=1.0, scale=0.5, min_side=0, min_pixels=0)
    lab = ds.labels
    matched = 0
    for _ in range(12):
        x, heat, *_ = s.sample()
        assert x.shape == (3, SAMPLE_H, SAMPLE_W)
        # every sample is some whole image at half size (maybe mirrored): its box peaks are those of
        # one image's boxes halved
        peaks = {tuple(p) for p in np.argwhere(heat[0] == 1.0)}
        for i in range(len(ds)):
            rows = [r for r in ds.rows(i) if lab["cls"][r] == 1]
            b = lab["box"][rows] / 2.0 if rows else np.zeros((0, 4), np.float32)
            for boxes in (b, np.stack([SAMPLE_W - b[:, 2], b[:, 1], SAMPLE_W - b[:, 0], b[:, 3]], 1)):
                h, *_ = encode_targets(boxes.astype(np.float32), np.zeros(len(boxes), np.int64), 1, SAMPLE_H, SAMPLE_W)
                if peaks and {tuple(p) for p in np.argwhere(h[0] == 1.0)} == peaks:
                    matched += 1
                    break
            else:
                continue
            break
    assert matched >= 3


def test_extra_training_sets_follow_the_plan():
    from toolkit.perception.train import TrainConfig, extra_sets

    cfg = TrainConfig()
    assert extra_sets(TrainConfig(overrides=()).plan("bottle", 500)) == []  # the default recipe: data.TRAIN alone
    assert D.TRAIN_CLOSE in extra_sets(cfg.plan("can", 500))
    assert D.TRAIN_SMALL.close_classes and D.TRAIN_SMALL.version() != D.TRAIN_CLOSE.version()
