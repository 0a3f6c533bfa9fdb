"""Adapter for user-supplied detectors in the YOLOv8 ONNX export format.

Ultralytics' ``yolo export format=onnx`` writes a graph with input ``images`` (1, 3, S, S) float32 RGB
in [0, 1] (the image letterboxed to S x S with grey 114 padding) and one output (1, 4 + C, N): per
candidate the box centre x, y, width and height in input pixels, then C class scores (already
sigmoid). This runner letterboxes, decodes, applies per-class non-maximum suppression and maps the
model's class indices to the catalogue's names through ``class_map`` (indices not in the map are
dropped), so a user with real Husky logs can put their own COCO model in the bank.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from ..classes import BY_NAME
from ..errors import PerceptionError
from ..messages import Detection
from .boxes import nms
from .detector import OnnxSessionDetector, check_rgb

# COCO-80 indices of the catalogue classes a stock COCO model knows (the paper's YOLOv3 COCO detector).
COCO_CLASS_MAP: dict[int, str] = {
    32: "ball", 39: "bottle", 41: "mug", 45: "bowl", 46: "banana", 47: "apple", 56: "chair",
    58: "plant", 60: "table", 63: "laptop", 24: "backpack", 73: "book",
}


def letterbox(rgb: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, float, float, float]:
    """Resize keeping the aspect ratio into ``size`` (w, h), grey padding; returns image, scale, pad x, pad y."""
    import cv2

    h, w = rgb.shape[:2]
    tw, th = size
    s = min(tw / w, th / h)
    nw, nh = int(round(w * s)), int(round(h * s))
    out = np.full((th, tw, 3), 114, np.uint8)
    px, py = (tw - nw) // 2, (th - nh) // 2
    out[py : py + nh, px : px + nw] = cv2.resize(rgb, (nw, nh), interpolation=cv2.INTER_LINEAR)
    return out, s, float(px), float(py)


class YoloV8Detector(OnnxSessionDetector):
    def __init__(self, name: str, model_path: str | Path, class_map: Mapping[int, str] | None = None,
                 cost_s: float = 0.0, threads: int = 1, conf: float = 0.25, iou: float = 0.45,
                 max_detections: int = 100) -> None:
        cmap = {int(k): str(v) for k, v in (class_map if class_map is not None else COCO_CLASS_MAP).items()}
        unknown = sorted(v for v in cmap.values() if v not in BY_NAME)
        if unknown:
            raise PerceptionError(
                f"detector {name!r}: class_map names {unknown} are not catalogue classes; use names from toolkit.classes"
            )
        super().__init__(name, model_path, tuple(dict.fromkeys(cmap[k] for k in sorted(cmap))), cost_s, threads)
        self.class_map = cmap
        self.conf, self.iou, self.max_detections = float(conf), float(iou), int(max_detections)

    def detect(self, rgb: np.ndarray, depth: np.ndarray | None = None) -> list[Detection]:
        rgb = check_rgb(rgb, self.name)
        h, w = rgb.shape[:2]
        img, s, px, py = letterbox(rgb, self.input_size())
        x = np.ascontiguousarray(img.transpose(2, 0, 1)[None], dtype=np.float32) * np.float32(1.0 / 255.0)
        sess = self.session
        out = sess.run(None, {sess.get_inputs()[0].name: x})[0]
        if out.ndim != 3 or out.shape[0] != 1 or out.shape[1] < 5:
            raise PerceptionError(
                f"detector {self.name!r}: output shape {out.shape} is not YOLOv8's (1, 4 + classes, candidates)"
            )
        pred = out[0].T  # (N, 4 + C)
        scores_all = pred[:, 4:]
        cls = scores_all.argmax(1)
        score = scores_all[np.arange(len(cls)), cls]
        ok = (score >= self.conf) & np.isin(cls, list(self.class_map))
        if not ok.any():
            return []
        b, cls, score = pred[ok, :4], cls[ok], score[ok]
        boxes = np.stack([b[:, 0] - b[:, 2] / 2, b[:, 1] - b[:, 3] / 2, b[:, 0] + b[:, 2] / 2, b[:, 1] + b[:, 3] / 2], 1)
        boxes = (boxes - np.array([px, py, px, py])) / s
        boxes = np.clip(boxes, 0, [w, h, w, h])
        dets: list[Detection] = []
        for c in np.unique(cls):
            m = np.nonzero(cls == c)[0]
            for k in nms(boxes[m], score[m], self.iou):
                i = m[k]
                dets.append(Detection(self.class_map[int(c)], tuple(float(v) for v in boxes[i]), float(score[i]), self.name))
        dets.sort(key=lambda d: -d.score)
        return dets[: self.max_detections]
