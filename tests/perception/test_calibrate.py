"""Score calibration: the fit recovers a known logistic model, the bank carries it, detections get it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from toolkit.errors import PerceptionError
from toolkit.perception.bank import DetectorBank
from toolkit.perception.calibrate import IDENTITY, SIZE_OUTLIER, Calibration, SizeModel, fit, fit_size, logit, sigmoid
from toolkit.perception.evaluate import score_class


def _records(a, b, n, seed=0):
    rng = np.random.default_rng(seed)
    s = rng.uniform(0.3, 0.95, n)
    p = 1 / (1 + np.exp(-(a * np.log(s / (1 - s)) + b)))
    return [(float(x), int(rng.random() < q)) for x, q in zip(s, p)]


def test_fit_recovers_a_known_model_and_ignores_scores_below_the_threshold():
    rec = _records(3.0, -1.0, 4000) + [(0.1, 1)] * 500  # below the threshold: not the detector's output
    cal = fit(rec, 0.3)
    assert cal.a == pytest.approx(3.0, abs=0.3) and cal.b == pytest.approx(-1.0, abs=0.2)
    assert cal.n == 4000
    assert cal.base_rate == pytest.approx(np.mean([t for s, t in rec if s >= 0.3]), abs=1e-3)
    # one weak detection is evidence against the object, one strong one for it
    assert cal.evidence(0.35) < 0 < cal.evidence(0.9)
    assert cal.p_true(0.35) < cal.p_true(0.6) < cal.p_true(0.9)


def test_degenerate_data_gives_the_identity_or_the_base_rate():
    assert fit([(0.5, 1)] * 5, 0.3) is IDENTITY  # too few
    only_true = fit([(0.4 + 0.001 * i, 1) for i in range(100)], 0.3)
    assert only_true.a == 0.0 and only_true.base_rate == pytest.approx(0.99)
    assert IDENTITY.p_true(0.7) == pytest.approx(0.7) and IDENTITY.evidence(0.7) == pytest.approx(logit(0.7))


def test_score_class_fits_on_the_operating_threshold():
    # image 1: a ball found at 0.9 and a false one at 0.35; repeated, so the fit has data
    dets = [[(0.9, (0, 0, 10, 10)), (0.35, (50, 50, 60, 60))]] * 30 + [[(0.5, (0, 0, 10, 10))]] * 30
    gts = [[((0, 0, 10, 10), True)]] * 60
    s = score_class(dets, gts, recall_threshold=0.3)
    assert s.calibration.n == 90
    assert s.calibration.p_true(0.9) > 0.9 and s.calibration.p_true(0.35) < 0.2
    assert s.calibration.recall == pytest.approx(1.0)  # at 0.3 every ball is found
    high = score_class(dets, gts, recall_threshold=0.6)  # the 0.5 ones are missed at 0.6: half the balls
    assert high.recall == pytest.approx(0.5) and high.calibration.recall == pytest.approx(0.5)
    few = score_class(dets[:5], gts[:5], recall_threshold=0.3)  # 5 objects: too few to measure a recall
    assert few.calibration.recall is None


def test_bank_loads_saves_and_applies_calibrations(tmp_path):
    import torch

    from toolkit.perception.model import NetSpec, TinyDet, export_onnx

    torch.manual_seed(0)
    export_onnx(TinyDet(NetSpec(1, 0.5)).eval(), tmp_path / "ball.onnx")
    (tmp_path / "bank.yaml").write_text(
        "format: aptk-detector-bank/1\n"
        "detectors:\n"
        "  - {name: ball, model: ball.onnx, classes: [ball], threshold: 0.0,\n"
        "     calibration: {ball: {a: 2.0, b: -0.5, base_rate: 0.8, n: 100}}}\n")
    bank = DetectorBank.load(tmp_path)
    cal = bank.get("ball").calibration["ball"]
    assert cal == Calibration(2.0, -0.5, 0.8, 100)
    assert cal.p_true(0.7) == pytest.approx(sigmoid(2.0 * logit(0.7) - 0.5))
    dets = bank.detect(np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8), ["ball"])
    assert dets
    for d in dets:
        assert d.p_true == pytest.approx(cal.p_true(d.score))
        x0, y0, x1, y1 = d.box
        on_border = min(x0, y0) <= 2 or x1 >= 318 or y1 >= 238
        # a box cut by the image border never counts against the object
        assert d.evidence == pytest.approx(max(0.0, cal.evidence(d.score)) if on_border else cal.evidence(d.score))
    bank.save(tmp_path / "copy.yaml")
    assert DetectorBank.load(tmp_path / "copy.yaml").get("ball").calibration["ball"] == cal
    assert bank.detection_probability(["ball"]) == {}  # no recall measured: the map keeps its own


def test_detection_probability_is_the_union_of_the_running_detectors_recalls(tmp_path):
    import torch

    from toolkit.perception.model import NetSpec, TinyDet, export_onnx

    torch.manual_seed(0)
    for n in ("ball", "general"):
        export_onnx(TinyDet(NetSpec(2 if n == "general" else 1, 0.5)).eval(), tmp_path / f"{n}.onnx")
    (tmp_path / "bank.yaml").write_text(
        "format: aptk-detector-bank/1\n"
        "detectors:\n"
        "  - {name: ball, model: ball.onnx, classes: [ball],\n"
        "     calibration: {ball: {a: 2.0, b: -0.5, base_rate: 0.8, n: 100, recall: 0.8}}}\n"
        "  - {name: general, model: general.onnx, classes: [ball, mug],\n"
        "     calibration: {ball: {a: 1, b: 0, base_rate: 0.5, n: 50, recall: 0.5}, mug: {a: 1, b: 0, base_rate: 0.5}}}\n")
    bank = DetectorBank.load(tmp_path)
    assert bank.get("ball").calibration["ball"].recall == 0.8
    assert bank.detection_probability(["ball"]) == pytest.approx({"ball": 0.8})
    assert bank.detection_probability(["general"]) == pytest.approx({"ball": 0.5})  # the mug: not measured
    assert bank.detection_probability(["ball", "general"]) == pytest.approx({"ball": 1 - 0.2 * 0.5})
    bank.save(tmp_path / "copy.yaml")
    assert DetectorBank.load(tmp_path / "copy.yaml").get("general").calibration["ball"].recall == 0.5


@pytest.mark.parametrize("cal, message", [
    ("{box: {a: 1, b: 0, base_rate: 0.5}}", "does not cover"),
    ("{ball: {a: 1, b: 0}}", "needs numbers"),
    ("{ball: {a: 1, b: 0, base_rate: 1.5}}", "base_rate must be in"),
    ("[1, 2]", "must map class names"),
    ("{ball: {a: 1, b: 0, base_rate: 0.5, recall: 1.2}}", "recall must be in"),
    ("{ball: {a: 1, b: 0, base_rate: 0.5, recall: high}}", "recall must be a number"),
])
def test_bad_calibrations_name_the_problem(tmp_path, cal, message):
    (tmp_path / "bank.yaml").write_text(
        f"format: aptk-detector-bank/1\ndetectors:\n  - {{name: ball, model: ball.onnx, classes: [ball], calibration: {cal}}}\n")
    with pytest.raises(PerceptionError, match=message):
        DetectorBank.load(tmp_path)


def test_shipped_bank_is_calibrated_where_the_pipeline_needs_it():
    bank = DetectorBank.load()
    for name in ("ball", "box", "crackers_box"):
        cal = bank.get(name).calibration.get(name)
        assert cal is not None and cal.n >= 100, f"{name}: no calibration in models/detectors/bank.yaml"
        assert 0 < cal.base_rate < 1 and math.isfinite(cal.a)


def test_size_model_separates_real_from_false_widths_and_bounds_one_odd_real_one():
    rng = np.random.default_rng(1)
    rec = [(float(r), 1) for r in rng.normal(0.0, 0.12, 400)] + [(float(r), 0) for r in rng.normal(0.1, 0.45, 200)]
    m = fit_size(rec)
    assert m.mu_real == pytest.approx(0.0, abs=0.03) and m.sd_real == pytest.approx(0.12, abs=0.02)
    assert m.sd_false == pytest.approx(0.45, abs=0.06) and m.n == 600
    assert m.evidence(0.0) > 1.0  # a ball-sized ball
    can_in_box = math.log(0.07 / 0.12)  # a can's width read as a ball's
    assert m.evidence(can_in_box) < -2.0
    assert m.evidence(5.0) >= math.log(SIZE_OUTLIER) - 1e-9  # the outlier share bounds the penalty
    assert fit_size(rec[:10]) is None  # too few to fit
    cal = Calibration(1.0, 0.0, 0.5, 10, m)
    assert Calibration.from_json(cal.to_json(), "here").size == SizeModel(**m.to_json())
    assert IDENTITY.size_evidence(can_in_box) == 0.0
    with pytest.raises(PerceptionError, match="spreads positive"):
        Calibration.from_json({**cal.to_json(), "size": {**m.to_json(), "sd_real": 0}}, "here")


def test_score_class_fits_the_size_model_from_width_ratios():
    rng = np.random.default_rng(2)
    dets, gts = [], []
    for _ in range(60):  # a real ball of the right width and a false one of a can's width, per image
        dets.append([(0.8, (0, 0, 10, 10), float(rng.normal(0.0, 0.1))),
                     (0.5, (50, 50, 60, 60), float(rng.normal(-0.55, 0.2))),
                     (0.2, (80, 80, 90, 90), 3.0)])  # below the operating point: not fitted
        gts.append([((0, 0, 10, 10), True)])
    s = score_class(dets, gts, recall_threshold=0.3)
    size = s.calibration.size
    assert size is not None and size.n == 120
    assert size.mu_real == pytest.approx(0.0, abs=0.05) and size.mu_false == pytest.approx(-0.55, abs=0.08)
