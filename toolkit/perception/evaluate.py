"""Evaluation on held-out rendered frames: per-class AP50 and recall, 3D centroid error, contained objects.

AP follows PASCAL VOC (all-point interpolated precision-recall area) at IoU 0.5. Objects with fewer
than 16x16 = 256 visible pixels are "ignored": they need not be found, and a detection on one is
neither a true nor a false positive. Each class is scored with the detector the bank would select
for it alone (its per-class detector), and the general detector is scored on its own classes.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..classes import CLASS_NAMES
from ..errors import PerceptionError
from ..messages import Detection, Frame
from ..transforms import Transform
from .boxes import iou
from .calibrate import IDENTITY, Calibration, fit, fit_size

MIN_EVAL_PIXELS = 16 * 16
EVAL_THRESHOLD = 0.05  # detections kept for the precision-recall curve
MIN_RECALL_OBJECTS = 10  # a calibration records the class's recall when at least this many objects count
CALIBRATION_IOU = 0.2  # a detection overlapping an object of its class this much is "real" for calibration
FALSE_IOU = 0.3  # a detection overlapping no object of its class this much is a false positive (as on the route)


def voc_ap(recall: np.ndarray, precision: np.ndarray) -> float:
    r = np.concatenate([[0.0], recall, [1.0]])
    p = np.concatenate([[0.0], precision, [0.0]])
    for i in range(len(p) - 2, -1, -1):
        p[i] = max(p[i], p[i + 1])
    idx = np.flatnonzero(r[1:] != r[:-1])
    return float(np.sum((r[idx + 1] - r[idx]) * p[idx + 1]))


@dataclass
class ClassScore:
    ap50: float
    recall: float
    count: int  # ground-truth objects counted (>= 256 visible pixels)
    detections: int
    calibration: Calibration = IDENTITY  # P(real | score) at the operating threshold (calibrate.py)
    # At the operating threshold: true / false positives of the AP matching (IoU 0.5, one detection per
    # object; detections of ignored objects are neither), precision = tp / (tp + fp)
    tp: int = 0
    fp: int = 0
    # false positives overlapping no object of the class (IoU < FALSE_IOU), by what they lie on: the
    # class of the object they overlap most (IoU >= FALSE_IOU), or "background" (walls, floor, obstacles)
    false_on: dict[str, int] | None = None
    images: int = 0

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else float("nan")

    @property
    def false_positives(self) -> int:
        return sum((self.false_on or {}).values())

    def to_json(self) -> dict:
        return {"ap50": round(self.ap50, 4), "recall": round(self.recall, 4), "count": self.count,
                "detections": self.detections}


def score_class(dets_per_image: list[list[tuple[float, tuple]]], gts_per_image: list[list[tuple[tuple, bool]]],
                iou_threshold: float = 0.5, recall_threshold: float = 0.3,
                others_per_image: list[list[tuple[str, tuple]]] | None = None) -> ClassScore:
    """``dets_per_image``: [(score, box)] or [(score, box, log width ratio or None)];
    ``gts_per_image``: [(box, counted)] (counted False = ignore). Recall and precision are measured at
    detections scoring at least ``recall_threshold`` (the bank's operating point), and the calibration
    (with its size model where width ratios are given) is fitted on those. ``others_per_image``
    [(class, box)] of every object in the image names what each false positive lies on."""
    records = []  # (score, tp)
    n_gt = 0
    n_det = 0
    found_at_op = 0
    fp_at_op = 0
    false_on: dict[str, int] = {}
    real = []  # (score, on a real object of the class) for the calibration
    sizes = []  # (log width ratio, real) of the detections at the operating point
    for k, (dets, gts) in enumerate(zip(dets_per_image, gts_per_image)):
        n_gt += sum(1 for _, c in gts if c)
        used = [False] * len(gts)
        for d in sorted(dets, key=lambda d: -d[0]):
            score, box = d[0], d[1]
            # the map's question is "is an object of this class there?", not "is the box right?": a loose
            # box, a second box on one object or a box on a small (ignored) one all count as real
            real.append((score, int(any(iou(box, g) >= CALIBRATION_IOU for g, _ in gts))))
            if len(d) > 2 and d[2] is not None and score >= recall_threshold:
                sizes.append((d[2], real[-1][1]))
            if score >= recall_threshold and not any(iou(box, g) >= FALSE_IOU for g, _ in gts):
                under = "background"
                if others_per_image is not None:
                    best_o = max(((iou(box, ob), c) for c, ob in others_per_image[k]), default=(0.0, ""))
                    under = best_o[1] if best_o[0] >= FALSE_IOU else "background"
                false_on[under] = false_on.get(under, 0) + 1
            best, bj = 0.0, -1
            for j, (g, counted) in enumerate(gts):
                if used[j] and counted:
                    continue
                v = iou(box, g)
                if v > best:
                    best, bj = v, j
            if bj >= 0 and best >= iou_threshold:
                if not gts[bj][1]:
                    continue  # a detection of an ignored object: neither true nor false positive
                used[bj] = True
                records.append((score, 1))
                if score >= recall_threshold:
                    found_at_op += 1
            else:
                records.append((score, 0))
                fp_at_op += score >= recall_threshold
            n_det += 1
    cal = fit(real, recall_threshold)
    cal = replace(cal, size=fit_size(sizes)) if cal.n else cal
    n_img = len(dets_per_image)
    if n_gt == 0:
        return ClassScore(float("nan"), float("nan"), 0, n_det, cal, 0, fp_at_op, false_on, n_img)
    if n_gt >= MIN_RECALL_OBJECTS:
        cal = replace(cal, recall=found_at_op / n_gt)
    records.sort(key=lambda r: -r[0])
    tp = np.cumsum([r[1] for r in records]) if records else np.zeros(0)
    fp = np.cumsum([1 - r[1] for r in records]) if records else np.zeros(0)
    rec = tp / n_gt
    prec = tp / np.maximum(tp + fp, 1e-9)
    return ClassScore(voc_ap(rec, prec) if len(records) else 0.0, found_at_op / n_gt, n_gt, n_det, cal,
                      found_at_op, fp_at_op, false_on, n_img)


def raw_detections(det, data, advance=lambda n: None) -> list[list[tuple[int, float, tuple]]]:
    """``det.raw`` at EVAL_THRESHOLD on every image of ``data``, cached beside the data set under a key
    of the model file's bytes and the decoding settings (the output is a function of those): a second
    evaluation reruns only the detectors that changed."""
    import hashlib
    import json

    from ..atomic import write_json_atomic

    h = hashlib.sha256(Path(det.model_path).read_bytes())
    h.update(json.dumps([EVAL_THRESHOLD, det.nms_iou, det.max_detections, data.version]).encode())
    path = Path(data.path) / "raw" / f"{det.name}-{h.hexdigest()[:16]}.json"
    if path in _RAW_MEMO:
        advance(len(data))
        return _RAW_MEMO[path]
    if path.is_file():
        try:
            out = [[(int(c), float(sc), tuple(float(v) for v in b)) for c, sc, b in img]
                   for img in json.loads(path.read_text())]
            if len(out) == len(data):
                advance(len(data))
                _RAW_MEMO[path] = out
                return out
        except (ValueError, TypeError):
            pass  # a damaged cache entry is computed again
    out = []
    for i in range(len(data)):
        out.append(det.raw(np.asarray(data.images[i]), threshold=EVAL_THRESHOLD))
        advance(1)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(path, [[[c, sc, list(b)] for c, sc, b in img] for img in out], indent=None)
    _RAW_MEMO[path] = out
    return out


_RAW_MEMO: dict[Path, list] = {}  # this process's raw outputs, by cache file


def camera_matrix(data, i: int) -> np.ndarray:
    """Image ``i``'s map <- optical-frame matrix (sets that keep their poses)."""
    return Transform.from_pose7(data.poses[i, 0]).matrix()


def checked(raw: list, det, verifier, depth: np.ndarray, k, camera: np.ndarray, around=()) -> list:
    """The raw outputs ``(class index, score, box)`` of ``det`` that ``verifier``'s depth check keeps, with
    ``around`` the containers the rest of the bank keeps in the image (verify.Verifier.kept)."""
    dets = [Detection(det.classes[j], b, s, det.name) for j, s, b in raw]
    keep = {id(d) for d in verifier.kept(dets, depth, k, camera, around)}
    return [r for r, d in zip(raw, dets) if id(d) in keep]


def containers_found(bank, data, verifier) -> list[list[tuple]]:
    """Per image, the boxes of the containers (verify: CONTAINERS) the bank's tiny detectors find at their
    operating thresholds and the check keeps: the context an object seen inside one is checked in."""
    from ..classes import CONTAINERS
    from ..sim.camera import default_intrinsics
    from .detector import TinyDetector

    k = default_intrinsics(data.images.shape[2], data.images.shape[1])
    per = [d for d in bank.detectors if isinstance(d, TinyDetector) and CONTAINERS & set(d.classes)]
    raws = {d.name: raw_detections(d, data) for d in per}
    out: list[list[tuple]] = []
    for i in range(len(data)):
        boxes: list[tuple] = []
        for d in per:
            dets = [Detection(d.classes[j], b, s, d.name) for j, s, b in raws[d.name][i]
                    if s >= d.threshold and d.classes[j] in CONTAINERS]
            if dets:
                boxes += [x.box for x in verifier.kept(dets, np.asarray(data.depth[i]), k, camera_matrix(data, i))]
        out.append(boxes)
    return out


def evaluate_2d(bank, data, *, detectors: list[str] | None = None, quiet: bool = False,
                thresholds: dict[str, float] | None = None, sizes: bool = True, verifier=None) -> dict:
    """Per-class AP50 / recall / precision / count on a rendered set for each tiny detector of the bank,
    at each detector's operating threshold (or ``thresholds[name]``); ``sizes`` False skips the width
    model of the calibration. With ``verifier`` (verify.Verifier; the set must keep depth and poses) only
    the detections its depth check keeps are scored, as the pipeline's lifter keeps them."""
    from ..progress import progress_bar
    from ..sim.camera import default_intrinsics
    from .detector import TinyDetector
    from .lift import log_width_ratio

    lab = data.labels
    names = detectors or [d.name for d in bank.detectors if isinstance(d, TinyDetector)]
    if verifier is not None and (data.depth is None or data.poses is None):
        raise PerceptionError(f"{data.path}: the depth check needs a set with depth and camera poses")
    depth = data.depth if sizes or verifier is not None else None  # with depth, the calibration learns the classes' widths too
    intr = default_intrinsics(data.images.shape[2], data.images.shape[1]) if depth is not None else None
    around = containers_found(bank, data, verifier) if verifier is not None else None
    out: dict = {}
    with progress_bar("evaluate", len(names) * len(data), quiet=quiet, unit="img") as advance:
        for name in names:
            det = bank.get(name)
            thr = (thresholds or {}).get(name, det.threshold)
            per_class_dets: dict[str, list] = {c: [] for c in det.classes}
            per_class_gts: dict[str, list] = {c: [] for c in det.classes}
            others: list[list[tuple[str, tuple]]] = []
            raws = raw_detections(det, data, advance)
            for i in range(len(data)):
                raw = raws[i]
                rows = data.rows(i)
                others.append([(CLASS_NAMES[int(lab["cls"][r])], tuple(lab["box"][r])) for r in rows])
                dep = np.asarray(depth[i]) if depth is not None else None
                if verifier is not None:
                    raw = checked(raw, det, verifier, dep, intr, camera_matrix(data, i), around[i] if around else ())
                    if not sizes:
                        dep = None
                for ci, c in enumerate(det.classes):
                    per_class_dets[c].append([
                        (s, b, log_width_ratio(Detection(c, b, s), dep, intr) if dep is not None and s >= thr else None)
                        for j, s, b in raw if j == ci])
                    k = CLASS_NAMES.index(c)
                    per_class_gts[c].append([(tuple(lab["box"][r]), bool(lab["pixels"][r] >= MIN_EVAL_PIXELS))
                                             for r in rows if lab["cls"][r] == k])
            out[name] = {c: score_class(per_class_dets[c], per_class_gts[c], recall_threshold=thr,
                                        others_per_image=others)
                         for c in det.classes}
    return out


def inside_recall(bank, data, min_pixels: int = MIN_EVAL_PIXELS, cached: CachedDetections | None = None) -> dict:
    """Recall (at the operating threshold) of objects inside a container, where at least ``min_pixels``
    of them are visible (the camera sees into the box)."""
    lab = data.labels
    found = total = 0
    per_class: dict[str, list[int]] = {}
    for i in range(len(data)):
        rows = [r for r in data.rows(i) if lab["inside"][r] and lab["pixels"][r] >= min_pixels]
        if not rows:
            continue
        cache: dict[str, list[Detection]] = {}
        for r in rows:
            c = CLASS_NAMES[int(lab["cls"][r])]
            if c not in bank.by_name:
                continue
            if c not in cache:
                cache[c] = cached.detect(i, [c]) if cached is not None else bank.get(c).detect(np.asarray(data.images[i]))
            ok = any(iou(d.box, tuple(lab["box"][r])) >= 0.5 for d in cache[c])
            found += ok
            total += 1
            per_class.setdefault(c, [0, 0])
            per_class[c][0] += ok
            per_class[c][1] += 1
    return {"recall": found / total if total else float("nan"), "count": total,
            "per_class": {c: {"found": f, "count": n} for c, (f, n) in sorted(per_class.items())}}


def frame_of(data, i: int) -> Frame:
    from ..sim.camera import default_intrinsics

    h, w = data.images.shape[1:3]
    cam = Transform.from_pose7(data.poses[i, 0])
    base = Transform.from_pose7(data.poses[i, 1])
    return Frame(0, default_intrinsics(w, h), cam, base, np.asarray(data.images[i]), np.asarray(data.depth[i]), index=i)


def evaluate_3d(data, lifter, *, min_pixels: int = 256, limit: int | None = None) -> dict:
    """Centroid error of lifted ground-truth boxes (the 3D step alone, given the true 2D box), by range.

    Using the ground-truth boxes separates the 3D step's error from the detector's; the pipeline's
    end-to-end error is this plus the detector's box error (``evaluate_3d_detected``).
    """
    lab = data.labels
    errs: list[tuple[float, float, str]] = []
    n = len(data) if limit is None else min(limit, len(data))
    for i in range(n):
        frame = frame_of(data, i)
        rows = [r for r in data.rows(i) if lab["pixels"][r] >= min_pixels]
        dets = [Detection(CLASS_NAMES[int(lab["cls"][r])], tuple(float(v) for v in lab["box"][r]), 1.0, "truth")
                for r in rows]
        obs = lifter.lift(frame, dets)
        by_det = {id(o.detection): o for o in obs}
        for r, d in zip(rows, dets):
            o = by_det.get(id(d))
            if o is None:
                continue
            errs.append((float(lab["range"][r]), float(np.linalg.norm(o.centroid - lab["center"][r])), d.class_name))
    return summarize_errors(errs)


class CachedDetections:
    """The bank's detections on the images of a data set, from the cached raw outputs (raw_detections)
    of its tiny detectors: the same as ``bank.detect`` on the image (the peaks at or above the
    operating threshold are the raw ones there), without running the networks again."""

    def __init__(self, bank, data) -> None:
        from .detector import TinyDetector

        self.bank, self.data = bank, data
        self.raws = {d.name: raw_detections(d, data) for d in bank.detectors if isinstance(d, TinyDetector)}
        # the bank's depth check, as the pipeline's lifter applies it, where the set keeps depth and poses
        self.verifier = bank.verifier if data.depth is not None and data.poses is not None else None
        self.around = containers_found(bank, data, self.verifier) if self.verifier is not None else None

    def detect(self, i: int, names) -> list[Detection]:
        from ..sim.camera import default_intrinsics

        h, w = self.data.images.shape[1:3]
        out: list[Detection] = []
        for n in names:
            det = self.bank.get(n)
            if n in self.raws:
                out += det.to_detections([r for r in self.raws[n][i] if r[1] >= det.threshold], w, h)
            else:
                out += det.detect(np.asarray(self.data.images[i]))
        if self.verifier is not None and out:
            k, cam, dep = default_intrinsics(w, h), camera_matrix(self.data, i), np.asarray(self.data.depth[i])
            out = self.verifier.kept(out, dep, k, cam, self.around[i] if self.around else ())
        return out


def evaluate_3d_detected(bank, data, lifter, *, min_pixels: int = 256, limit: int | None = None,
                         cached: CachedDetections | None = None) -> dict:
    """End to end: each class's detector on the image, matched to the truth at IoU 0.5, then lifted."""
    lab = data.labels
    errs: list[tuple[float, float, str]] = []
    n = len(data) if limit is None else min(limit, len(data))
    for i in range(n):
        frame = frame_of(data, i)
        rows = [r for r in data.rows(i) if lab["pixels"][r] >= min_pixels]
        classes = sorted({CLASS_NAMES[int(lab["cls"][r])] for r in rows} & set(bank.names))
        dets = cached.detect(i, classes) if cached is not None else bank.detect(frame.rgb, classes)
        obs = lifter.lift(frame, dets)
        for r in rows:
            c = CLASS_NAMES[int(lab["cls"][r])]
            g = tuple(lab["box"][r])
            best = max((o for o in obs if o.class_name == c and o.detection is not None),
                       key=lambda o: iou(o.detection.box, g), default=None)
            if best is None or iou(best.detection.box, g) < 0.5:
                continue
            errs.append((float(lab["range"][r]), float(np.linalg.norm(best.centroid - lab["center"][r])), c))
    return summarize_errors(errs)


def summarize_errors(errs: list[tuple[float, float, str]]) -> dict:
    e = np.array([x[1] for x in errs]) if errs else np.zeros(0)
    r = np.array([x[0] for x in errs]) if errs else np.zeros(0)
    out = {}
    for label, lim in (("within_3m", 3.0), ("within_4_5m", 4.5)):
        m = r <= lim
        out[label] = {"median_m": float(np.median(e[m])) if m.any() else float("nan"),
                      "p90_m": float(np.percentile(e[m], 90)) if m.any() else float("nan"), "count": int(m.sum())}
    per_class: dict[str, list[float]] = {}
    for rr, ee, c in errs:
        if rr <= 4.5:
            per_class.setdefault(c, []).append(ee)
    out["per_class_median_m"] = {c: round(float(np.median(v)), 4) for c, v in sorted(per_class.items())}
    return out


def evaluate_route(bank, world_name: str = "indoor-controlled", step_m: float = 0.3, min_pixels: int = MIN_EVAL_PIXELS) -> dict:
    """On a bundled world's route (the benchmark's frames): per-class recall of objects with at least
    ``min_pixels`` visible, false positives per frame (at the operating thresholds, whole bank), and
    whether each object inside a container is found in the frames that see into it."""
    from ..sim.world import load_world
    from ..sim.camera import camera_in_base, default_intrinsics
    from ..sim.render import Renderer
    import math

    world = load_world(world_name)
    ren = Renderer(world, default_intrinsics(), seed=0)
    pts = [(world.robot_start.x, world.robot_start.y)] + list(world.route)
    found: dict[str, list[int]] = {}
    inside: dict[str, list[int]] = {}
    fps = frames = 0
    by_detector: dict[str, int] = {}  # which detectors the false positives come from
    for (x0, y0), (x1, y1) in zip(pts[:-1], pts[1:]):
        d = math.hypot(x1 - x0, y1 - y0)
        yaw = math.atan2(y1 - y0, x1 - x0)
        for i in range(max(1, int(d / step_m))):
            t = i * step_m / d
            base = Transform.from_xy_yaw(x0 + t * (x1 - x0), y0 + t * (y1 - y0), yaw)
            cam = base @ camera_in_base()
            res = ren.render(cam)
            dets = bank.checked(bank.detect(res.rgb, bank.names), res.depth, ren.intrinsics, cam.matrix())
            frames += 1
            for oid, box in res.boxes.items():
                o = world.by_id[oid]
                hit = any(dd.class_name == o.class_name and iou(dd.box, box) >= 0.5 for dd in dets)
                if res.visible_pixels[oid] >= min_pixels:
                    found.setdefault(o.class_name, [0, 0])
                    found[o.class_name][0] += hit
                    found[o.class_name][1] += 1
                    if o.parent_relation == "inside":
                        inside.setdefault(oid, [0, 0])
                        inside[oid][0] += hit
                        inside[oid][1] += 1
            for dd in dets:
                if not any(world.by_id[oid].class_name == dd.class_name and iou(dd.box, box) >= 0.3
                           for oid, box in res.boxes.items()):
                    fps += 1
                    by_detector[dd.detector] = by_detector.get(dd.detector, 0) + 1
    tot = [sum(v[0] for v in found.values()), sum(v[1] for v in found.values())]
    return {"world": world_name, "frames": frames, "recall": tot[0] / tot[1] if tot[1] else float("nan"),
            "count": tot[1], "false_positives_per_frame": fps / max(1, frames),
            "false_positives_by_detector": dict(sorted(by_detector.items(), key=lambda kv: (-kv[1], kv[0]))),
            "per_class": {c: {"found": f, "count": n} for c, (f, n) in sorted(found.items())},
            "inside": {oid: {"found": f, "frames_seen_into": n} for oid, (f, n) in sorted(inside.items())}}
