"""The depth check: a second look at each detection with the aligned depth image and the camera pose.

Out of the generator most false positives lie on no object at all (walls, cabinets, floors; docs/perception.md):
an image patch that looks like a banana to the detector, but whose depth says otherwise. A real object of
the class has its class's size at its depth, stands out from what is behind it, and sits where objects
sit. ``features`` measures that for one detection:

- the detector's score (its logit);
- the box's width and height at the object's depth against the class's size (``log_width_ratio``; its
  square, as both too small and too large count against);
- the share of the ring of pixels just outside the box that lies well behind the object (an object in
  front of its background; a patch of wall has its ring at its own depth);
- the depth spread inside the middle half of the box, over the depth (a flat patch against an edge);
- the height of the box's centre above the floor, and the depth itself.

``Verifier`` is a logistic model of "a real object of the class" on those features (standardized), with
weights shared by all classes plus a per-class correction and bias, fitted (``fit``) on the calibration
sets' detections at the operating point: scenes no detector was trained or selected on. Each class's
threshold keeps a share of its real detections there (``KEEP``). The bank keeps it (``verifier:`` in
bank.yaml); the pipeline's lifter drops what it rejects before the map sees it (``Verifier.kept``: an
object seen inside a container the check keeps is not checked, its surroundings being the container's
inside), and ``aptk perception eval`` scores the bank with it, as the closed loop meets the detections.
The shipped bank has none: docs/perception.md, "The sixth round", says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..classes import BY_NAME, CONTAINERS
from ..errors import PerceptionError
from ..messages import Detection
from .calibrate import logit

FEATURES = ("logit_score", "width_ratio", "width_ratio_sq", "width_known", "height_ratio", "height_ratio_sq",
            "ring_behind", "spread", "height_m", "depth_m")
KEEP = 0.95  # share of each class's real detections on the calibration sets a threshold keeps
MIN_REAL = 15  # a class with fewer real detections there keeps all of its detections
RIDGE_SHARED, RIDGE_CLASS = 1e-3, 1e-2  # per detection; the per-class corrections are pulled harder to 0
REAL_IOU = 0.3  # a detection overlapping an object of its class this much is real (evaluate.FALSE_IOU)


def features(det: Detection, depth: np.ndarray, k, camera: np.ndarray) -> np.ndarray | None:
    """The FEATURES of ``det`` (float64), or None where the middle half of its box has no depth (nothing
    to check: the detection is kept). ``camera``: the 4x4 map <- optical-frame matrix."""
    from .lift import log_width_ratio, middle_depths

    cls = BY_NAME.get(det.class_name)
    if cls is None:
        return None
    h, w = depth.shape
    x0, y0, x1, y1 = (float(v) for v in det.box)
    bw, bh = x1 - x0, y1 - y0
    if bw <= 0 or bh <= 0:
        return None
    mid = middle_depths(det.box, depth)  # as log_width_ratio reads them: the same median
    if not len(mid):
        return None
    q10, z, q90 = quantiles(mid, (0.1, 0.5, 0.9))
    m = max(3.0, 0.25 * max(bw, bh))
    X0, Y0, X1, Y1 = int(max(x0 - m, 0)), int(max(y0 - m, 0)), int(min(x1 + m, w)), int(min(y1 + m, h))
    ring = np.array(depth[Y0:Y1, X0:X1], dtype=np.float64)
    ring[int(max(y0, 0)) - Y0:int(min(y1, h)) - Y0, int(max(x0, 0)) - X0:int(min(x1, w)) - X0] = -1.0
    ring = ring[ring > 0]
    noise = 0.01 + 0.004 * z * z
    behind = float(np.mean(ring > z + max(0.05, 3 * noise))) if len(ring) else 1.0
    u, v = (x0 + x1) / 2, (y0 + y1) / 2
    centre = camera[:3, :3] @ np.array([(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z]) + camera[:3, 3]
    r = log_width_ratio(det, depth, k, median=z)
    hr = math.log(max(bh * z / k.fy, 1e-3) / cls.size[2])
    s = min(max(float(det.score), 1e-4), 1 - 1e-4)
    rr = 0.0 if r is None else r
    return np.array([logit(s), rr, rr * rr, 0.0 if r is None else 1.0, hr, hr * hr, behind,
                     (q90 - q10) / max(z, 0.3), float(centre[2]), z])


def inside_any(box, containers) -> bool:
    """Whether ``box``'s centre lies inside one of the ``containers``' boxes and it is the smaller."""
    x0, y0, x1, y1 = box
    u, v, area = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) * (y1 - y0)
    return any(c[0] <= u <= c[2] and c[1] <= v <= c[3] and area < (c[2] - c[0]) * (c[3] - c[1]) for c in containers)


def quantiles(a: np.ndarray, qs: tuple[float, ...]) -> tuple[float, ...]:
    """``np.percentile(a, 100 * q)`` for each q (linear interpolation), from one partial sort: several
    times faster on the few thousand pixels of a box than numpy's own calls."""
    n = len(a)
    pos = [q * (n - 1) for q in qs]
    idx = sorted({int(math.floor(p)) for p in pos} | {min(int(math.floor(p)) + 1, n - 1) for p in pos})
    part = np.partition(a, idx)
    out = []
    for p in pos:
        i = int(math.floor(p))
        lo, hi = float(part[i]), float(part[min(i + 1, n - 1)])
        out.append(lo + (p - i) * (hi - lo))
    return tuple(out)


@dataclass(frozen=True)
class Verifier:
    mean: np.ndarray  # (F,) feature standardization
    scale: np.ndarray  # (F,)
    weights: np.ndarray  # (F,) shared by every class
    class_weights: dict[str, np.ndarray]  # class -> (F,) correction
    bias: dict[str, float]
    threshold: dict[str, float]  # class -> lowest P(real) kept (0: every detection kept)
    keep: float = KEEP
    n: int = 0  # detections fitted on

    def p_real(self, cls: str, f: np.ndarray) -> float:
        x = (f - self.mean) / self.scale
        w = self.weights + self.class_weights.get(cls, 0.0)
        z = float(x @ w) + self.bias.get(cls, 0.0)
        return 1.0 / (1.0 + math.exp(-z)) if z >= 0 else math.exp(z) / (1.0 + math.exp(z))

    def accepts(self, det: Detection, depth: np.ndarray, k, camera: np.ndarray) -> bool:
        """Whether ``det`` passes: a class without a threshold, or a box without depth, always does."""
        thr = self.threshold.get(det.class_name, 0.0)
        if thr <= 0.0:
            return True
        f = features(det, depth, k, camera)
        return f is None or self.p_real(det.class_name, f) >= thr

    def kept(self, detections: Sequence[Detection], depth: np.ndarray, k, camera: np.ndarray,
             around: Sequence[tuple] = ()) -> list[Detection]:
        """The detections of one frame that pass, in their order. Containers (open boxes, buckets) are
        checked first; an object whose box's centre lies inside a kept container's box (or one of
        ``around``: containers found in the frame by detectors not among these) passes unchecked: seen
        into a box, what surrounds it is the box's inside, not a background behind it, and the features
        say nothing there (docs/perception.md, "The sixth round")."""
        ok = [det.class_name in CONTAINERS and self.accepts(det, depth, k, camera) for det in detections]
        around = list(around) + [d.box for d, o in zip(detections, ok) if o]
        return [d for d, o in zip(detections, ok)
                if o or (d.class_name not in CONTAINERS and (inside_any(d.box, around) or self.accepts(d, depth, k, camera)))]

    def to_json(self) -> dict:
        r = lambda a: [round(float(x), 6) for x in a]  # noqa: E731
        return {"features": list(FEATURES), "keep": self.keep, "n": self.n, "mean": r(self.mean),
                "scale": r(self.scale), "weights": r(self.weights),
                "classes": {c: {"weights": r(self.class_weights[c]), "bias": round(self.bias[c], 6),
                                "threshold": round(self.threshold[c], 6)} for c in sorted(self.class_weights)}}

    @staticmethod
    def from_json(d, where: str) -> "Verifier":
        """A verifier from bank.yaml, checked: one whose feature list, lengths or numbers are not what
        this code computes is refused (a model fitted on other features would gate at random)."""
        def vec(v, at: str) -> np.ndarray:
            try:
                a = np.asarray(v, dtype=np.float64)
            except (TypeError, ValueError):
                a = None
            if a is None or a.shape != (len(FEATURES),) or not np.isfinite(a).all():
                raise PerceptionError(f"{where}: {at} must be {len(FEATURES)} finite numbers, got {v!r}")
            return a

        def num(v, at: str, lo: float = -math.inf, hi: float = math.inf) -> float:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                raise PerceptionError(f"{where}: {at} must be a number in [{lo}, {hi}], got {v!r}")
            return float(v)

        if not isinstance(d, dict):
            raise PerceptionError(f"{where}: the verifier must be a mapping with features, mean, scale, weights, classes")
        if d.get("features") != list(FEATURES):
            raise PerceptionError(f"{where}: verifier features {d.get('features')!r} are not this toolkit's "
                                  f"{list(FEATURES)}; refit it with `aptk perception fit-verifier`")
        mean, scale, weights = vec(d.get("mean"), "mean"), vec(d.get("scale"), "scale"), vec(d.get("weights"), "weights")
        if (scale <= 0).any():
            raise PerceptionError(f"{where}: verifier scale must be positive")
        classes = d.get("classes")
        if not isinstance(classes, dict) or not classes:
            raise PerceptionError(f"{where}: verifier 'classes' must map class names to weights, bias, threshold")
        cw, bias, thr = {}, {}, {}
        for c, e in classes.items():
            if c not in BY_NAME:
                raise PerceptionError(f"{where}: verifier class {c!r} is not a catalogue class")
            if not isinstance(e, dict):
                raise PerceptionError(f"{where}: verifier class {c}: expected weights, bias, threshold")
            cw[c] = vec(e.get("weights"), f"classes.{c}.weights")
            bias[c] = num(e.get("bias"), f"classes.{c}.bias")
            thr[c] = num(e.get("threshold"), f"classes.{c}.threshold", 0.0, 1.0)
        return Verifier(mean, scale, weights, cw, bias, thr, num(d.get("keep", KEEP), "keep", 0.0, 1.0),
                        int(num(d.get("n", 0), "n", 0)))


def fit(records: list[tuple[str, np.ndarray, bool, bool]], keep: float = KEEP) -> Verifier:
    """The verifier from (class, features, real, matched) records: real = overlaps an object of the class
    (IoU >= REAL_IOU), matched = a true positive of the AP matching (IoU >= 0.5). Ridge-penalized logistic
    regression by Newton's method; each class's threshold keeps ``keep`` of its matched detections."""
    if not records:
        raise PerceptionError("fit-verifier: no detections to fit on")
    classes = sorted({c for c, *_ in records})
    ci = {c: i for i, c in enumerate(classes)}
    X = np.stack([f for _, f, _, _ in records])
    y = np.array([float(t) for _, _, t, _ in records])
    cidx = np.array([ci[c] for c, *_ in records])
    mean, scale = X.mean(0), X.std(0)
    scale[scale < 1e-6] = 1.0
    Xn = (X - mean) / scale
    n, F, C = len(X), X.shape[1], len(classes)
    # parameters: shared weights (F), per-class corrections (C x F), per-class biases (C)
    P = F + C * F + C
    D = np.zeros((n, P))
    D[:, :F] = Xn
    for j in range(C):
        m = cidx == j
        D[m, F + j * F:F + (j + 1) * F] = Xn[m]
        D[m, F + C * F + j] = 1.0
    ridge = np.r_[np.full(F, RIDGE_SHARED * n), np.full(C * F, RIDGE_CLASS * n), np.full(C, 1e-6 * n)]
    theta = np.zeros(P)
    for _ in range(60):
        z = np.clip(D @ theta, -30, 30)
        p = 1.0 / (1.0 + np.exp(-z))
        g = D.T @ (p - y) + ridge * theta
        H = (D * (p * (1 - p))[:, None]).T @ D + np.diag(ridge)
        step = np.linalg.solve(H, g)
        theta -= step
        if np.max(np.abs(step)) < 1e-7:
            break
    w = theta[:F]
    cw = {c: theta[F + ci[c] * F:F + (ci[c] + 1) * F].copy() for c in classes}
    bias = {c: float(theta[F + C * F + ci[c]]) for c in classes}
    ver = Verifier(mean, scale, w, cw, bias, {c: 0.0 for c in classes}, keep, n)
    thr = {}
    for c in classes:
        ps = np.sort([ver.p_real(c, f) for cc, f, _, matched in records if cc == c and matched])
        thr[c] = float(ps[int((1.0 - keep) * len(ps))]) if len(ps) >= MIN_REAL and keep < 1.0 else 0.0
    return Verifier(mean, scale, w, cw, bias, thr, keep, n)


def collect(bank, data) -> list[tuple[str, np.ndarray, bool, bool]]:
    """(class, features, real, matched) of every tiny detector's detections at its operating threshold on a
    rendered set that keeps depth and poses (the raw outputs are cached: evaluate.raw_detections)."""
    from ..classes import CLASS_NAMES
    from ..sim.camera import default_intrinsics
    from .boxes import iou
    from .detector import TinyDetector
    from .evaluate import MIN_EVAL_PIXELS, camera_matrix, raw_detections

    if data.depth is None or data.poses is None:
        raise PerceptionError(f"{data.path}: fitting the depth check needs a set with depth and camera poses")
    lab = data.labels
    k = default_intrinsics(data.images.shape[2], data.images.shape[1])
    out = []
    for det in bank.detectors:
        if not isinstance(det, TinyDetector):
            continue
        raws = raw_detections(det, data)
        for i in range(len(data)):
            todo = [(j, s, b) for j, s, b in raws[i] if s >= det.threshold]
            if not todo:
                continue
            dep, cam = np.asarray(data.depth[i]), camera_matrix(data, i)
            rows = data.rows(i)
            for j, s, b in todo:
                c = det.classes[j]
                gts = [(tuple(lab["box"][r]), bool(lab["pixels"][r] >= MIN_EVAL_PIXELS)) for r in rows
                       if CLASS_NAMES[int(lab["cls"][r])] == c]
                f = features(Detection(c, b, s, det.name), dep, k, cam)
                if f is not None:
                    out.append((c, f, any(iou(b, g) >= REAL_IOU for g, _ in gts),
                                any(iou(b, g) >= 0.5 and counted for g, counted in gts)))
    return out
