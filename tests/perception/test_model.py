"""The tiny detector network: targets, decoding, ONNX export that matches torch."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from toolkit.perception.model import STRIDE, ExportWrapper, NetSpec, TinyDet, decode, encode_targets, export_onnx


def test_targets_peak_at_box_centre_and_regress_its_sides():
    boxes = np.array([[40.0, 20.0, 72.0, 60.0]], np.float32)
    heat, ign, ltrb, regw = encode_targets(boxes, np.array([0]), 1, 120, 160)
    assert heat.shape == (1, 15, 20)
    iy, ix = np.unravel_index(np.argmax(heat[0]), heat[0].shape)
    assert heat[0, iy, ix] == 1.0 and (iy, ix) == (5, 7)
    cx, cy = (ix + 0.5) * STRIDE, (iy + 0.5) * STRIDE
    assert ltrb[:, iy, ix] == pytest.approx([cx - 40, cy - 20, 72 - cx, 60 - cy])
    assert regw[iy, ix] == 1.0 and not ign.any()


def test_ignored_objects_mask_the_heat_loss():
    heat, ign, _, regw = encode_targets(np.array([[40, 20, 72, 60]], np.float32), np.array([-1]), 1, 120, 160)
    assert heat.max() == 0 and ign.max() == 1 and regw.max() == 0


def test_decode_recovers_the_encoded_box():
    boxes = np.array([[40.0, 20.0, 72.0, 60.0], [100, 70, 120, 90]], np.float32)
    heat, _, ltrb, _ = encode_targets(boxes, np.array([0, 0]), 1, 120, 160)
    peak = heat.copy()  # every cell is its own max except where the pooled max is larger
    from scipy.ndimage import maximum_filter

    peak = maximum_filter(heat, size=(1, 3, 3), mode="constant")
    dets = decode(heat, peak, ltrb, 0.5)
    got = sorted(tuple(round(v) for v in d[2]) for d in dets)
    assert got == [(40, 20, 72, 60), (100, 70, 120, 90)]


def test_decode_keeps_one_box_per_large_object_and_separate_classes():
    # Two peaks far apart on one wide object (as on a table across the image) predict nearly the same box.
    heat = np.zeros((2, 15, 20), np.float32)
    heat[0, 7, 4], heat[0, 7, 15] = 0.9, 0.6  # class 0: two peaks, one object
    heat[1, 7, 15] = 0.5  # class 1 at the same place: another class, kept
    ltrb = np.zeros((4, 15, 20), np.float32)
    for x in (4, 15):
        cx, cy = (x + 0.5) * STRIDE, 7.5 * STRIDE
        ltrb[:, 7, x] = [cx - 10, cy - 30, 150 - cx, 90 - cy]
    dets = decode(heat, heat.copy(), ltrb, 0.3, nms_iou=0.5)
    assert [(c, round(s, 1)) for c, s, _ in dets] == [(0, 0.9), (1, 0.5)]
    assert len(decode(heat, heat.copy(), ltrb, 0.3)) == 3  # the peak test alone keeps both peaks


def test_onnx_export_matches_torch(tmp_path):
    import onnxruntime as ort

    torch.manual_seed(0)
    net = TinyDet(NetSpec(2, 0.5))
    for m in net.modules():  # non-trivial BatchNorm statistics, so folding is exercised
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.uniform_(-0.2, 0.2)
            m.running_var.uniform_(0.5, 2.0)
    net.eval()
    export_onnx(net, tmp_path / "m.onnx", 96, 128)
    x = np.random.default_rng(0).random((1, 3, 96, 128), dtype=np.float32)
    with torch.no_grad():
        ref = [t.numpy() for t in ExportWrapper(net)(torch.from_numpy(x))]
    got = ort.InferenceSession(str(tmp_path / "m.onnx"), providers=["CPUExecutionProvider"]).run(None, {"image": x})
    assert got[0].shape == (1, 2, 12, 16) and got[2].shape == (1, 4, 12, 16)
    for a, b in zip(got, ref):
        np.testing.assert_allclose(a, b, rtol=2e-2, atol=2e-2)  # weights are stored as float16
