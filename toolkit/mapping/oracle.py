"""Oracle detections from ground truth, for the map evaluation, the oracle ablation and the tests.

``TruthBank`` is a detector bank (``pipeline.stages.DetectorBank``) whose detectors report what the
renderer says is visible: the boxes and pixel counts of a frame's /sim/ground_truth, for the classes of
the detectors asked for and with enough pixels. It carries the names and costs of the bank it stands in
for, so adaptive perception still selects as it would. Images are matched to their truth by hash
(``register`` each frame, or wrap the source with ``RegisteringSim``/``RegisteringDataset``); that also
holds for keyframes re-decoded during re-analysis (PNG is lossless). The map then measures the map
(and the language, policy and executive) apart from the trained detectors.

``oracle_observations`` goes one step further for map tests: perfectly associated 3D observations.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np

from ..messages import Detection, Frame, Observation3D
from ..transforms import Transform

MIN_PIXELS = 60  # a visible object with fewer pixels than this is not detected
SCORE = 0.95


@dataclass(frozen=True)
class TruthDetector:
    """One oracle detector: a name, the classes it reports and the cost AP selection weighs it by."""

    name: str
    classes: tuple[str, ...]
    cost_s: float = 0.0


def as_box(b: Sequence[float]) -> tuple[float, float, float, float]:
    return (float(b[0]), float(b[1]), float(b[2]), float(b[3]))


def image_key(rgb: np.ndarray) -> str:
    return hashlib.sha1(np.ascontiguousarray(rgb).tobytes()).hexdigest()


class TruthBank:
    """See the module docstring. ``detectors``: the bank stood in for (anything with name, classes and
    cost_s), or ``TruthBank.per_class(classes)`` for one detector per class."""

    def __init__(self, detectors: Iterable[Any], *, min_pixels: int = MIN_PIXELS, score: float = SCORE) -> None:
        self.detectors = tuple(TruthDetector(d.name, tuple(d.classes), float(d.cost_s)) for d in detectors)
        self.by_name = {d.name: d for d in self.detectors}
        self.min_pixels = int(min_pixels)
        self.score = float(score)
        self.truth: dict[str, dict] = {}
        self.calls: list[tuple[str, ...]] = []  # the detector names of every detect call, in order

    @staticmethod
    def per_class(classes: Iterable[str], *, cost_s: float = 0.01, **kw: Any) -> "TruthBank":
        return TruthBank([TruthDetector(c, (c,), cost_s) for c in classes], **kw)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.detectors)

    def register(self, frame: Frame) -> None:
        """Remember ``frame``'s ground truth for its image (frames without any are ignored)."""
        if frame.ground_truth is not None:
            self.truth[image_key(frame.rgb)] = dict(frame.ground_truth)

    def detect(self, rgb: np.ndarray, names: Sequence[str]) -> list[Detection]:
        self.calls.append(tuple(names))
        gt = self.truth.get(image_key(rgb))
        if not gt:
            return []
        want = {c for n in names for c in self.by_name[n].classes}
        return [Detection(v["class"], as_box(v["box"]), self.score, v["class"])
                for v in gt.get("visible", ()) if v["class"] in want and v.get("pixels", 0) >= self.min_pixels]

    def size_evidence(self, det: Detection, log_ratio: float) -> float:
        return 0.0  # oracle boxes carry no calibration

    def checked(self, detections: Sequence[Detection], depth: np.ndarray, k, camera: np.ndarray) -> list[Detection]:
        return list(detections)  # the truth needs no depth check

    def detection_probability(self, names: Sequence[str]) -> dict[str, float]:
        """None measured: the truth finds every object it shows, so the map keeps its own detection probability."""
        return {}

    def close(self) -> None:
        return None


class RegisteringSim:
    """A simulator whose every rendered frame's truth goes to the oracle bank (the rest passes through)."""

    def __init__(self, sim: Any, bank: TruthBank) -> None:
        self.sim, self.bank = sim, bank

    def __getattr__(self, name: str) -> Any:
        return getattr(self.sim, name)

    def frame(self) -> Frame:
        f = self.sim.frame()
        self.bank.register(f)
        return f


class RegisteringDataset:
    """A dataset whose frames' /sim/ground_truth goes to the oracle bank as they are read."""

    def __init__(self, ds: Any, bank: TruthBank) -> None:
        self.ds, self.bank = ds, bank

    def __getattr__(self, name: str) -> Any:
        return getattr(self.ds, name)

    def __len__(self) -> int:
        return len(self.ds)

    def frames(self, *args: Any) -> Iterator[Frame]:
        for f in self.ds.frames(*args):
            self.bank.register(f)
            yield f


def oracle_detections(world, boxes: dict, pixels: dict, classes: Iterable[str], *, min_pixels: int = 40,
                      score: float = SCORE) -> list[Detection]:
    """Detections of a renderer result's visible objects of ``classes`` (map tests without a Frame)."""
    classes = set(classes)
    out: list[Detection] = []
    for oid, box in boxes.items():
        o = world.by_id.get(oid)
        if o is None or o.class_name not in classes or pixels.get(oid, 0) < min_pixels:
            continue
        out.append(Detection(o.class_name, as_box(box), score, f"oracle_{o.class_name}"))
    return out


def drive_route(start: tuple[float, float, float], route, step_m: float = 0.3, turn_rad: float = 0.6):
    """Poses (x, y, yaw) along ``route`` at most ``step_m`` and ``turn_rad`` apart (turn, then drive)."""
    x, y, yaw = start
    out = [(x, y, yaw)]
    for wx, wy in route:
        while math.hypot(wx - x, wy - y) > 1e-6:
            want = math.atan2(wy - y, wx - x)
            d_yaw = (want - yaw + math.pi) % (2 * math.pi) - math.pi
            if abs(d_yaw) > 1e-6:
                yaw += max(-turn_rad, min(turn_rad, d_yaw))
                if abs(d_yaw) > turn_rad:
                    out.append((x, y, yaw))
                    continue
            d = min(step_m, math.hypot(wx - x, wy - y))
            x, y = x + d * math.cos(yaw), y + d * math.sin(yaw)
            out.append((x, y, yaw))
    return out


def turn_to(pose, target_xy, turn_rad: float = 0.6):
    """Poses turning in place from ``pose`` until facing ``target_xy``."""
    x, y, yaw = pose
    want = math.atan2(target_xy[1] - y, target_xy[0] - x)
    out: list[tuple[float, float, float]] = []
    while True:
        d = (want - yaw + math.pi) % (2 * math.pi) - math.pi
        if abs(d) < 1e-6:
            return out
        yaw += max(-turn_rad, min(turn_rad, d))
        out.append((x, y, yaw))


def oracle_observations(world, frame, result, classes: Iterable[str], rng, *, min_pixels: int = 40,
                        sigma: tuple[float, float] = (0.02, 0.01), score: float = SCORE):
    """Observations of the visible objects of ``classes`` at their true centres plus noise.

    ``sigma`` is (a, b) of a standard deviation a + b * range per axis; the covariance says so. A
    perfect-association, unbiased lifter: tests of the map use it to separate mapping from perception.
    """
    cam = np.asarray(frame.camera_pose.translation, dtype=float)
    out = []
    for det in oracle_detections(world, result.boxes, result.visible_pixels, classes, min_pixels=min_pixels,
                                 score=score):
        oid = next(i for i, b in result.boxes.items()
                   if as_box(b) == det.box and world.by_id[i].class_name == det.class_name)
        o = world.by_id[oid]
        p = np.asarray(o.position, dtype=float)
        rng_m = float(np.linalg.norm(p - cam))
        s = sigma[0] + sigma[1] * rng_m
        out.append(Observation3D(o.class_name, score, p + rng.normal(0.0, s, 3), np.asarray(o.size, dtype=float),
                                 np.eye(3) * s * s, frame.stamp_ns, rng_m, cam, det, result.visible_pixels.get(oid, 0)))
    return out


def oracle_observations_gt(world, frame, classes: Iterable[str], rng, *, min_pixels: int = 40,
                           sigma: tuple[float, float] = (0.02, 0.01), score: float = SCORE):
    """Like ``oracle_observations`` but from the frame's /sim/ground_truth dict (simulator or dataset).

    The true centre is moved into the frame's *believed* map (``frame.camera_pose`` composed with the
    inverse of the true camera pose), as a real lifter working from drifting odometry would place it.
    """
    gt = frame.ground_truth or {}
    if "camera_pose" not in gt:
        return []
    to_believed = frame.camera_pose @ Transform.from_pose7(gt["camera_pose"]).inverse()
    cam = np.asarray(frame.camera_pose.translation, dtype=float)
    classes = set(classes)
    out = []
    for v in gt.get("visible", []):
        o = world.by_id.get(v["id"])
        if o is None or o.class_name not in classes or v.get("pixels", 0) < min_pixels:
            continue
        p = to_believed.apply(np.asarray(o.position, dtype=float))
        rng_m = float(np.linalg.norm(p - cam))
        s = sigma[0] + sigma[1] * rng_m
        det = Detection(o.class_name, as_box(v["box"]), score, f"oracle_{o.class_name}")
        out.append(Observation3D(o.class_name, score, p + rng.normal(0.0, s, 3), np.asarray(o.size, dtype=float),
                                 np.eye(3) * s * s, frame.stamp_ns, rng_m, cam, det, int(v.get("pixels", 0))))
    return out


class TruthLifter:
    """A lifter (``pipeline.stages.Lifter``) that puts each detection of a visible object at its true
    centre plus noise, in the frame's believed map (``oracle_observations_gt``): perfect association,
    so map tests driven through the pipeline measure the map apart from the depth lifting."""

    def __init__(self, world: Any, rng: np.random.Generator, *, sigma: tuple[float, float] = (0.02, 0.01)) -> None:
        self.world, self.rng, self.sigma = world, rng, sigma

    def lift(self, frame: Frame, detections: Sequence[Detection]) -> list[Observation3D]:
        gt = frame.ground_truth or {}
        if not detections or "camera_pose" not in gt:
            return []
        by_box = {(v["class"], as_box(v["box"])): v for v in gt.get("visible", ())}
        to_believed = frame.camera_pose @ Transform.from_pose7(gt["camera_pose"]).inverse()
        cam = np.asarray(frame.camera_pose.translation, dtype=float)
        out = []
        for det in detections:
            v = by_box.get((det.class_name, as_box(det.box)))
            o = self.world.by_id.get(v["id"]) if v is not None else None
            if v is None or o is None:
                continue
            p = to_believed.apply(np.asarray(o.position, dtype=float))
            rng_m = float(np.linalg.norm(p - cam))
            s = self.sigma[0] + self.sigma[1] * rng_m
            out.append(Observation3D(o.class_name, det.score, p + self.rng.normal(0.0, s, 3),
                                     np.asarray(o.size, dtype=float), np.eye(3) * s * s, frame.stamp_ns, rng_m, cam,
                                     det, int(v.get("pixels", 0))))
        return out
