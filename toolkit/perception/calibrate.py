"""Score calibration: how likely a detection at score s is a real object of its class.

A detector's raw score is not a probability, and each detector's scale differs: the ball detector's
false positives on crackers boxes score 0.3-0.4, its true balls at 1.5 m 0.6-0.8. The map needs
evidence it can add up over frames, so each (detector, class) gets a logistic model fitted on the
held-out set's detections at or above the operating threshold ("real" = the box overlaps an object of
that class, IoU >= 0.2, counted or too small to count: the map asks whether an object is there, not
whether the box is tight)::

    P(real | s) = sigmoid(a * logit(s) + b)

with ``base_rate`` the fraction of real ones among those detections. A new landmark starts at
log-odds logit(P(real | s)); every further detection adds its log-likelihood ratio
``logit(P(real | s)) - logit(base_rate)`` (Bayes with the held-out prior divided out): a detection
scoring like the detector's typical false positive is evidence *against* the object. Detectors
without a calibration (user-supplied YOLO models, ground-truth oracles) use P(real | s) = s and a
base rate of 0.5.

Size: where depth is known, the detection's box width at the object's depth, in metres, against the
class's nominal width, ``r = log(width_m / class width)``, tells a ball (12 cm) from a can inside a box
(7 cm) that the image alone cannot. ``SizeModel`` holds r's normal for real detections and for false
ones (fitted on the same held-out detections); its log-likelihood ratio is added to the score's, as if
score and size were independent given real or false (naive Bayes). Real detections mix in a 5 % share
of the false ones' spread, so one odd-sized real detection costs at most log(0.05) = -3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import PerceptionError

EPS = 1e-4
MAX_LOGODDS = 8.0
MIN_RECORDS = 20  # fewer detections than this: no fit, the identity calibration


def logit(p: float) -> float:
    p = min(max(float(p), EPS), 1.0 - EPS)
    return math.log(p / (1.0 - p))


def sigmoid(x: float) -> float:
    return 1.0 / (1.0 + math.exp(-x)) if x >= 0 else math.exp(x) / (1.0 + math.exp(x))


SIZE_OUTLIER = 0.05  # share of real detections whose width follows the false ones' spread
MIN_SIZE_SD = 0.05


def _log_normal_pdf(x: float, mu: float, sd: float) -> float:
    return -0.5 * ((x - mu) / sd) ** 2 - math.log(sd) - 0.5 * math.log(2 * math.pi)


@dataclass(frozen=True)
class SizeModel:
    """Normals of r = log(box width at the object's depth / class width) for real and false detections."""

    mu_real: float
    sd_real: float
    mu_false: float
    sd_false: float
    n: int = 0

    def evidence(self, log_ratio: float) -> float:
        """Log-likelihood ratio real / not real of a detection whose width ratio is ``log_ratio``."""
        lf = _log_normal_pdf(log_ratio, self.mu_false, self.sd_false)
        lr = float(np.logaddexp(math.log(1 - SIZE_OUTLIER) + _log_normal_pdf(log_ratio, self.mu_real, self.sd_real),
                                math.log(SIZE_OUTLIER) + lf))
        return lr - lf

    def to_json(self) -> dict:
        return {"mu_real": round(self.mu_real, 4), "sd_real": round(self.sd_real, 4),
                "mu_false": round(self.mu_false, 4), "sd_false": round(self.sd_false, 4), "n": self.n}

    @staticmethod
    def from_json(d, where: str) -> "SizeModel":
        try:
            v = [float(d[k]) for k in ("mu_real", "sd_real", "mu_false", "sd_false")]
        except (KeyError, TypeError, ValueError):
            raise PerceptionError(f"{where}: a size model needs numbers mu_real, sd_real, mu_false, sd_false, got {d!r}") from None
        if not all(map(math.isfinite, v)) or v[1] <= 0 or v[3] <= 0:
            raise PerceptionError(f"{where}: size model means must be finite and spreads positive, got {d!r}")
        return SizeModel(*v, int(d.get("n", 0)))


def fit_size(records: list[tuple[float, int]]) -> SizeModel | None:
    """The two normals from (log width ratio, real) records; None with fewer than ``MIN_RECORDS`` of either."""
    real = np.array([r for r, t in records if t and math.isfinite(r)])
    false = np.array([r for r, t in records if not t and math.isfinite(r)])
    if len(real) < MIN_RECORDS or len(false) < MIN_RECORDS:
        return None
    return SizeModel(float(real.mean()), max(float(real.std()), MIN_SIZE_SD),
                     float(false.mean()), max(float(false.std()), MIN_SIZE_SD), len(real) + len(false))


@dataclass(frozen=True)
class Calibration:
    a: float = 1.0
    b: float = 0.0
    base_rate: float = 0.5
    n: int = 0  # detections it was fitted on (0: the identity)
    size: SizeModel | None = None  # width evidence where depth is known (None: not fitted)
    # the detector's recall of the class at its operating threshold on the set this was fitted on (objects of
    # 256 visible pixels or more; None: not measured): the map's detection probability (DetectorBank.detection_probability)
    recall: float | None = None

    def p_true(self, score: float) -> float:
        return sigmoid(max(-MAX_LOGODDS, min(MAX_LOGODDS, self.a * logit(score) + self.b)))

    def evidence(self, score: float) -> float:
        """Log-likelihood ratio real / not real of one more detection at ``score``."""
        return logit(self.p_true(score)) - logit(self.base_rate)

    def size_evidence(self, log_ratio: float) -> float:
        """Log-likelihood ratio of the detection's width (0 without a size model)."""
        return 0.0 if self.size is None else self.size.evidence(log_ratio)

    def to_json(self) -> dict:
        d = {"a": round(self.a, 4), "b": round(self.b, 4), "base_rate": round(self.base_rate, 4), "n": self.n}
        if self.size is not None:
            d["size"] = self.size.to_json()
        if self.recall is not None:
            d["recall"] = round(self.recall, 4)
        return d

    @staticmethod
    def from_json(d, where: str) -> "Calibration":
        if not isinstance(d, dict):
            raise PerceptionError(f"{where}: a calibration must be a mapping with a, b, base_rate")
        try:
            a, b, r = float(d["a"]), float(d["b"]), float(d["base_rate"])
        except (KeyError, TypeError, ValueError):
            raise PerceptionError(f"{where}: a calibration needs numbers a, b and base_rate, got {d!r}") from None
        if not (0.0 < r < 1.0) or not all(map(math.isfinite, (a, b))):
            raise PerceptionError(f"{where}: calibration base_rate must be in (0, 1) and a, b finite, got {d!r}")
        size = SizeModel.from_json(d["size"], f"{where}.size") if d.get("size") is not None else None
        recall = d.get("recall")
        if recall is not None:
            try:
                recall = float(recall)
            except (TypeError, ValueError):
                raise PerceptionError(f"{where}: calibration recall must be a number in [0, 1], got {recall!r}") from None
            if not 0.0 <= recall <= 1.0:
                raise PerceptionError(f"{where}: calibration recall must be in [0, 1], got {recall!r}")
        return Calibration(a, b, r, int(d.get("n", 0)), size, recall)


IDENTITY = Calibration()


def fit(records: list[tuple[float, int]], threshold: float, l2: float = 1e-3) -> Calibration:
    """Logistic regression of ``tp`` on logit(score) over the records scoring at least ``threshold``
    (Newton's method on two parameters, a small ridge keeps separable data finite)."""
    rec = [(s, t) for s, t in records if s >= threshold]
    if len(rec) < MIN_RECORDS:
        return IDENTITY
    x = np.array([logit(s) for s, _ in rec])
    y = np.array([float(t) for _, t in rec])
    base = float(np.clip(y.mean(), 0.01, 0.99))
    if y.min() == y.max():  # all real or all false: only the base rate is known
        return Calibration(0.0, logit(base), base, len(rec))
    X = np.column_stack([x, np.ones_like(x)])
    w = np.array([1.0, 0.0])
    for _ in range(50):
        p = 1.0 / (1.0 + np.exp(-np.clip(X @ w, -30, 30)))
        g = X.T @ (p - y) + l2 * w
        h = (X * (p * (1 - p))[:, None]).T @ X + l2 * np.eye(2)
        step = np.linalg.solve(h, g)
        w -= step
        if np.max(np.abs(step)) < 1e-8:
            break
    return Calibration(float(w[0]), float(w[1]), base, len(rec))
