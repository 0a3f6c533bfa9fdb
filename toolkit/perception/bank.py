"""The detector bank: a YAML config listing detectors, the classes each covers and its measured cost.

Format ``aptk-detector-bank/1`` (see docs/perception.md)::

    format: aptk-detector-bank/1
    runtime: {intra_op_threads: 1, workers: 2}   # chosen by `aptk perception profile`
    detectors:
      - {name: ball, type: tiny, model: ball.onnx, classes: [ball], cost_s: 0.0027, threshold: 0.3}
      - {name: general, type: tiny, model: general.onnx, classes: [ball, bottle, ...], cost_s: 0.01}
      - {name: coco, type: yolov8, model: /path/yolov8n.onnx, class_map: {32: ball, 41: mug}, cost_s: 0.05}

Model paths are relative to the YAML file. ``detect(rgb, names)`` runs just the named detectors,
sequentially or on a small thread pool (onnxruntime releases the GIL), as ``runtime`` says.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import yaml

from ..atomic import write_text_atomic
from ..classes import BY_NAME
from ..errors import PerceptionError
from ..messages import Detection
from .detector import Detector, TinyDetector
from .verify import Verifier
from .yolo import YoloV8Detector
from ..resources import DETECTORS_DIR

FORMAT = "aptk-detector-bank/1"
DEFAULT_BANK = DETECTORS_DIR / "bank.yaml"


@dataclass(frozen=True)
class Runtime:
    intra_op_threads: int = 1
    workers: int = 2


class DetectorBank:
    def __init__(self, detectors: Sequence[Detector], runtime: Runtime = Runtime(), path: Path | None = None,
                 raw: dict | None = None, verifier: Verifier | None = None) -> None:
        names = [d.name for d in detectors]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise PerceptionError(f"detector bank {path or ''}: duplicate detector names {dup}")
        self.detectors: tuple[Detector, ...] = tuple(detectors)
        self.by_name = {d.name: d for d in self.detectors}
        self.runtime = runtime
        self.path = path
        self.raw = raw or {}
        self.verifier = verifier  # the depth check (verify.py); None: every detection goes on to the map
        self._pool: ThreadPoolExecutor | None = None
        self.set_runtime(runtime)

    # ------------------------------------------------------------ loading and saving

    @staticmethod
    def load(path: str | Path | None = None) -> "DetectorBank":
        path = Path(path) if path is not None else DEFAULT_BANK
        if path.is_dir():
            path = path / "bank.yaml"
        if not path.is_file():
            raise PerceptionError(
                f"detector bank {path} not found; train one with `aptk perception train` or pass --bank"
            )
        try:
            d = yaml.safe_load(path.read_text(encoding="utf-8"))
        except yaml.YAMLError as e:
            raise PerceptionError(f"{path}: not valid YAML: {e}") from None
        return DetectorBank.from_dict(d, path)

    @staticmethod
    def from_dict(d, path: Path) -> "DetectorBank":
        where = str(path)
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise PerceptionError(f"{where}: expected a mapping with format: {FORMAT}")
        rt = d.get("runtime") or {}
        try:
            runtime = Runtime(int(rt.get("intra_op_threads", 1)), int(rt.get("workers", 2)))
        except (TypeError, ValueError):
            raise PerceptionError(f"{where}: runtime.intra_op_threads and runtime.workers must be integers") from None
        entries = d.get("detectors")
        if not isinstance(entries, list) or not entries:
            raise PerceptionError(f"{where}: 'detectors' must be a non-empty list")
        dets = [_make_detector(e, i, path.parent, where) for i, e in enumerate(entries)]
        verifier = Verifier.from_json(d["verifier"], f"{where}: verifier") if d.get("verifier") is not None else None
        return DetectorBank(dets, runtime, path, d, verifier)

    def save(self, path: str | Path | None = None) -> Path:
        """Write the bank back (costs and runtime as they are now), keeping each entry's other fields."""
        path = Path(path) if path is not None else self.path
        if path is None:
            raise PerceptionError("detector bank has no path to save to")
        d = dict(self.raw) if self.raw else {"format": FORMAT}
        d["format"] = FORMAT
        d["runtime"] = {"intra_op_threads": self.runtime.intra_op_threads, "workers": self.runtime.workers}
        old = {e.get("name"): e for e in d.get("detectors", []) if isinstance(e, dict)}
        entries = []
        for det in self.detectors:
            e = dict(old.get(det.name, {}))
            e["name"] = det.name
            e["cost_s"] = round(float(det.cost_s), 6)
            if isinstance(det, TinyDetector):  # `aptk perception eval --record` picks it
                e["threshold"] = round(float(det.threshold), 4)
            cal = getattr(det, "calibration", None)
            if cal:
                e["calibration"] = {c: v.to_json() for c, v in cal.items()}
            entries.append(e)
        d["detectors"] = entries
        if self.verifier is not None:
            d["verifier"] = self.verifier.to_json()
        else:
            d.pop("verifier", None)
        write_text_atomic(path, yaml.safe_dump(d, sort_keys=False, width=120))
        return path

    # ------------------------------------------------------------ running

    @property
    def names(self) -> tuple[str, ...]:
        """Every detector (exhaustive perception runs them all)."""
        return tuple(d.name for d in self.detectors)

    @property
    def classes(self) -> frozenset[str]:
        return frozenset(c for d in self.detectors for c in d.classes)

    def get(self, name: str) -> Detector:
        try:
            return self.by_name[name]
        except KeyError:
            raise PerceptionError(f"no detector {name!r} in the bank; detectors are {', '.join(self.names)}") from None

    def set_runtime(self, runtime: Runtime) -> None:
        self.runtime = runtime
        for d in self.detectors:
            d.set_threads(runtime.intra_op_threads)
        if self._pool is not None:
            self._pool.shutdown(wait=False)
            self._pool = None

    def detect(self, rgb: np.ndarray, names: Sequence[str], depth: np.ndarray | None = None) -> list[Detection]:
        """Run just the named detectors on one image; detections in the order of ``names``."""
        dets = [self.get(n) for n in names]
        if self.runtime.workers <= 1 or len(dets) <= 1:
            return [x for d in dets for x in d.detect(rgb, depth)]
        if self._pool is None:
            self._pool = ThreadPoolExecutor(self.runtime.workers, thread_name_prefix="aptk-detect")
        futures = [self._pool.submit(d.detect, rgb, depth) for d in dets]
        return [x for f in futures for x in f.result()]

    def size_evidence(self, det: Detection, log_ratio: float) -> float:
        """The log-likelihood ratio of a detection's width (its detector's calibration; 0 without one)."""
        d = self.by_name.get(det.detector)
        cal = getattr(d, "calibration", {}).get(det.class_name) if d is not None else None
        return cal.size_evidence(log_ratio) if cal is not None else 0.0

    def checked(self, detections: Sequence[Detection], depth: np.ndarray, k, camera: np.ndarray) -> list[Detection]:
        """The detections of one frame the depth check keeps (``camera``: the 4x4 map <- optical-frame
        matrix; verify.Verifier.kept); all of them without a verifier."""
        return list(detections) if self.verifier is None else self.verifier.kept(detections, depth, k, camera)

    def detection_probability(self, names: Sequence[str]) -> dict[str, float]:
        """Per class the named detectors cover, how likely at least one of them finds a visible object of it:
        1 - prod(1 - recall) over those whose calibration measured a recall at its operating threshold
        (calibrate.Calibration.recall; taken as independent). Classes no such detector covers are left
        out: the map keeps its own detection probability for them."""
        miss: dict[str, float] = {}
        for n in names:
            cal = getattr(self.get(n), "calibration", None) or {}
            for c, v in cal.items():
                if v.recall is not None:
                    miss[c] = miss.get(c, 1.0) * (1.0 - v.recall)
        return {c: 1.0 - m for c, m in miss.items()}

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


def _calibrations(d, classes, at: str) -> dict:
    from .calibrate import Calibration

    if d is None:
        return {}
    if not isinstance(d, dict):
        raise PerceptionError(f"{at}: 'calibration' must map class names to {{a, b, base_rate}}")
    bad = sorted(set(d) - set(classes))
    if bad:
        raise PerceptionError(f"{at}: calibration for classes {bad} the detector does not cover")
    return {c: Calibration.from_json(v, f"{at}: calibration.{c}") for c, v in d.items()}


def _make_detector(e, i: int, base: Path, where: str) -> Detector:
    at = f"{where}: detectors[{i}]"
    if not isinstance(e, dict):
        raise PerceptionError(f"{at}: expected a mapping with name, type, model, classes")
    for key in ("name", "model"):
        if not isinstance(e.get(key), str) or not e[key]:
            raise PerceptionError(f"{at}: missing or empty '{key}'")
    kind = e.get("type", "tiny")
    model = Path(e["model"])
    model = model if model.is_absolute() else base / model
    cost = e.get("cost_s", 0.0)
    if not isinstance(cost, (int, float)) or cost < 0:
        raise PerceptionError(f"{at}: cost_s must be a non-negative number of seconds, got {cost!r}")
    if kind == "tiny":
        classes = e.get("classes")
        if not isinstance(classes, list) or not classes:
            raise PerceptionError(f"{at}: 'classes' must be a non-empty list of class names")
        bad = [c for c in classes if c not in BY_NAME]
        if bad:
            raise PerceptionError(f"{at}: unknown classes {bad}; classes are {', '.join(BY_NAME)}")
        nms = e.get("nms_iou")
        if nms is not None and (isinstance(nms, bool) or not isinstance(nms, (int, float)) or not 0.0 < nms <= 1.0):
            raise PerceptionError(f"{at}: nms_iou must be a number in (0, 1] (or absent: no box NMS), got {nms!r}")
        return TinyDetector(e["name"], model, classes, float(cost), threshold=float(e.get("threshold", 0.3)),
                            calibration=_calibrations(e.get("calibration"), classes, at), nms_iou=nms)
    if kind == "yolov8":
        cmap = e.get("class_map")
        if cmap is not None and not isinstance(cmap, dict):
            raise PerceptionError(f"{at}: class_map must map model class indices to catalogue names")
        return YoloV8Detector(e["name"], model, cmap, float(cost), conf=float(e.get("conf", 0.25)),
                              iou=float(e.get("iou", 0.45)))
    raise PerceptionError(f"{at}: type must be 'tiny' or 'yolov8', got {kind!r}")
