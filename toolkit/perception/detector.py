"""The ``Detector`` interface and the onnxruntime runner of the bank's own tiny detectors.

A detector takes an RGB image (H x W x 3 uint8; optionally the aligned depth, which these ignore)
and returns 2D ``Detection``s. It knows its classes and its measured cost (seconds per 320x240 frame,
written by ``aptk perception profile``). Sessions are created lazily so loading a bank is cheap.
"""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Sequence

import numpy as np

from ..errors import PerceptionError
from ..messages import Detection
from .calibrate import IDENTITY

BORDER_PX = 2.0  # a box this close to the image border is of a truncated object


def check_rgb(rgb: np.ndarray, who: str) -> np.ndarray:
    a = np.asarray(rgb)
    if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
        raise PerceptionError(
            f"detector {who!r}: expected an H x W x 3 uint8 RGB image, got shape {a.shape} dtype {a.dtype}"
        )
    return a


def make_session(path: Path, threads: int = 1):
    """An onnxruntime CPU session with a fixed intra-op thread count (see docs/perception.md)."""
    import onnxruntime as ort

    if not Path(path).is_file():
        raise PerceptionError(f"detector model {path} not found; run `aptk perception train` or fix the bank config")
    so = ort.SessionOptions()
    so.intra_op_num_threads = max(1, int(threads))
    so.inter_op_num_threads = 1
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    so.log_severity_level = 3
    from ..integrity import verified_onnx

    data = verified_onnx(path)  # sha256 against the metadata, finite weights (a flipped byte still loads)
    try:
        return ort.InferenceSession(data, so, providers=["CPUExecutionProvider"])
    except Exception as e:  # onnxruntime raises its own opaque types for bad files
        raise PerceptionError(f"detector model {path} cannot be loaded by onnxruntime: {e}") from None


class Detector(ABC):
    """Image in, 2D detections out; ``classes`` it can report and ``cost_s`` it costs per frame."""

    name: str
    classes: tuple[str, ...]
    cost_s: float

    @abstractmethod
    def detect(self, rgb: np.ndarray, depth: np.ndarray | None = None) -> list[Detection]: ...

    def set_threads(self, threads: int) -> None:  # runners with sessions rebuild them lazily
        pass

    def load(self) -> None:
        """Open whatever the detector reads lazily (model files), so it no longer needs them."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, classes={list(self.classes)}, cost_s={self.cost_s:.4f})"


class OnnxSessionDetector(Detector):
    """Shared lazy-session handling for ONNX-backed detectors."""

    def __init__(self, name: str, model_path: str | Path, classes: Sequence[str], cost_s: float = 0.0,
                 threads: int = 1) -> None:
        self.name = name
        self.model_path = Path(model_path)
        self.classes = tuple(classes)
        self.cost_s = float(cost_s)
        self.threads = int(threads)
        self._session = None
        self._lock = threading.Lock()

    def set_threads(self, threads: int) -> None:
        if threads != self.threads:
            self.threads = int(threads)
            self._session = None

    @property
    def session(self):
        if self._session is None:
            with self._lock:
                if self._session is None:
                    self._session = make_session(self.model_path, self.threads)
        return self._session

    def load(self) -> None:
        _ = self.session

    def input_size(self) -> tuple[int, int]:
        """(width, height) the graph expects."""
        shape = self.session.get_inputs()[0].shape
        h, w = shape[2], shape[3]
        if not isinstance(h, int) or not isinstance(w, int):
            return (640, 640)
        return (w, h)


class TinyDetector(OnnxSessionDetector):
    """One of the bank's own networks (``toolkit.perception.model``), single- or multi-class."""

    def __init__(self, name: str, model_path: str | Path, classes: Sequence[str], cost_s: float = 0.0,
                 threads: int = 1, threshold: float = 0.3, max_detections: int = 30,
                 calibration: dict | None = None, nms_iou: float | None = None) -> None:
        super().__init__(name, model_path, classes, cost_s, threads)
        self.threshold = float(threshold)
        self.nms_iou = None if nms_iou is None else float(nms_iou)  # box NMS after the peak test (None: off)
        self.max_detections = int(max_detections)
        self.calibration = dict(calibration or {})  # class -> calibrate.Calibration

    def raw(self, rgb: np.ndarray, threshold: float | None = None) -> list[tuple[int, float, tuple[float, float, float, float]]]:
        """(class index, score, box) for every heat peak above ``threshold``, in image pixels."""
        from .model import decode

        rgb = check_rgb(rgb, self.name)
        h, w = rgb.shape[:2]
        iw, ih = self.input_size()
        img = rgb
        if (w, h) != (iw, ih):
            import cv2

            img = cv2.resize(rgb, (iw, ih), interpolation=cv2.INTER_AREA)
        x = np.ascontiguousarray(img.transpose(2, 0, 1)[None], dtype=np.float32) * np.float32(1.0 / 255.0)
        heat, peak, ltrb = self.session.run(None, {"image": x})
        dets = decode(heat[0], peak[0], ltrb[0], self.threshold if threshold is None else threshold,
                      self.max_detections, (iw, ih), self.nms_iou)
        if (w, h) != (iw, ih):
            sx, sy = w / iw, h / ih
            dets = [(c, s, (b[0] * sx, b[1] * sy, b[2] * sx, b[3] * sy)) for c, s, b in dets]
        return dets

    def detect(self, rgb: np.ndarray, depth: np.ndarray | None = None) -> list[Detection]:
        h, w = np.asarray(rgb).shape[:2]
        return self.to_detections(self.raw(rgb), w, h)

    def to_detections(self, raw, w: int, h: int) -> list[Detection]:
        """``raw`` peaks (at or above ``threshold``) of a ``w`` x ``h`` image as calibrated Detections."""
        out = []
        for c, score, box in raw:
            if c >= len(self.classes):
                continue
            cal = self.calibration.get(self.classes[c], IDENTITY)
            ev = cal.evidence(score)
            if box[0] <= BORDER_PX or box[1] <= BORDER_PX or box[2] >= w - BORDER_PX or box[3] >= h - BORDER_PX:
                ev = max(ev, 0.0)  # cut by the image border: a low score says "truncated", not "not there"
            out.append(Detection(self.classes[c], box, score, self.name, cal.p_true(score), ev))
        return out
