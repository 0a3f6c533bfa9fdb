"""The YOLOv8 ONNX adapter on a small graph built here with onnx.helper."""

from __future__ import annotations

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper, numpy_helper

from toolkit.errors import PerceptionError
from toolkit.perception.bank import DetectorBank
from toolkit.perception.yolo import YoloV8Detector, nms


def make_yolo(path, pred: np.ndarray, size: int = 64) -> None:
    """A graph with YOLOv8's interface: images (1, 3, S, S) -> output0 (1, 4 + C, N) = pred (+ 0 * input)."""
    const = numpy_helper.from_array(pred.astype(np.float32)[None], "pred")
    zero = numpy_helper.from_array(np.array(0.0, np.float32), "zero")
    nodes = [
        helper.make_node("ReduceSum", ["images"], ["s"], keepdims=0),
        helper.make_node("Mul", ["s", "zero"], ["z"]),
        helper.make_node("Add", ["pred", "z"], ["output0"]),
    ]
    graph = helper.make_graph(
        nodes, "yolo-test",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, size, size])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, [1, pred.shape[0], pred.shape[1]])],
        [const, zero],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.checker.check_model(model)
    onnx.save(model, str(path))


def candidates():
    # columns: cx, cy, w, h, score class 0, class 1, class 2 (model pixels of a 64x64 letterboxed input)
    rows = [
        [32, 32, 20, 10, 0.90, 0.0, 0.0],  # class 0, best
        [33, 32, 20, 10, 0.80, 0.0, 0.0],  # class 0, overlaps the first: suppressed
        [10, 20, 6, 6, 0.0, 0.70, 0.0],  # class 1
        [50, 40, 8, 8, 0.0, 0.0, 0.95],  # class 2: not in the class map, dropped
        [20, 50, 8, 8, 0.10, 0.0, 0.0],  # below conf
    ]
    return np.array(rows, np.float32).T  # (4 + C, N)


def test_decodes_letterboxed_boxes_with_nms_and_class_map(tmp_path):
    make_yolo(tmp_path / "y.onnx", candidates())
    det = YoloV8Detector("coco", tmp_path / "y.onnx", {0: "ball", 1: "mug"}, conf=0.25, iou=0.45)
    rgb = np.zeros((240, 320, 3), np.uint8)
    dets = det.detect(rgb)
    assert [d.class_name for d in dets] == ["ball", "mug"]
    ball = dets[0]
    # 320x240 -> 64x64: scale 0.2, 8 px of padding above and below
    assert ball.box == pytest.approx((110.0, 95.0, 210.0, 145.0), abs=1e-3)
    assert ball.score == pytest.approx(0.9)
    assert ball.detector == "coco"
    assert dets[1].box == pytest.approx((35.0, 45.0, 65.0, 75.0), abs=1e-3)
    assert det.classes == ("ball", "mug")


def test_rejects_unknown_class_names(tmp_path):
    make_yolo(tmp_path / "y.onnx", candidates())
    with pytest.raises(PerceptionError, match="not catalogue classes"):
        YoloV8Detector("coco", tmp_path / "y.onnx", {0: "sports ball"})


def test_wrong_output_shape_is_a_clear_error(tmp_path):
    make_yolo(tmp_path / "y.onnx", np.zeros((3, 5), np.float32))
    det = YoloV8Detector("coco", tmp_path / "y.onnx", {0: "ball"})
    with pytest.raises(PerceptionError, match="not YOLOv8"):
        det.detect(np.zeros((240, 320, 3), np.uint8))


def test_yolo_detector_in_a_bank_yaml(tmp_path):
    make_yolo(tmp_path / "y.onnx", candidates())
    (tmp_path / "bank.yaml").write_text(
        "format: aptk-detector-bank/1\n"
        "detectors:\n"
        "  - {name: coco, type: yolov8, model: y.onnx, class_map: {0: ball, 1: mug}, cost_s: 0.05}\n"
    )
    bank = DetectorBank.load(tmp_path / "bank.yaml")
    assert bank.names == ("coco",)
    assert bank.get("coco").classes == ("ball", "mug")
    dets = bank.detect(np.zeros((240, 320, 3), np.uint8), ["coco"])
    assert {d.class_name for d in dets} == {"ball", "mug"}


def test_nms_keeps_separate_boxes():
    boxes = np.array([[0, 0, 10, 10], [1, 1, 11, 11], [20, 20, 30, 30]], float)
    assert nms(boxes, np.array([0.9, 0.8, 0.7]), 0.5) == [0, 2]
