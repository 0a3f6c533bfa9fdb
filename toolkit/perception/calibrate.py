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


@dataclass(frozen=True)
class Calibration:
    a: float = 1.0
    b: float = 0.0
    base_rate: float = 0.5
    n: int = 0  # detections it was fitted on (0: the identity)

    def p_true(self, score: float) -> float:
        return sigmoid(max(-MAX_LOGODDS, min(MAX_LOGODDS, self.a * logit(score) + self.b)))

    def evidence(self, score: float) -> float:
        """Log-likelihood ratio real / not real of one more detection at ``score``."""
        return logit(self.p_true(score)) - logit(self.base_rate)

    def to_json(self) -> dict:
        return {"a": round(self.a, 4), "b": round(self.b, 4), "base_rate": round(self.base_rate, 4), "n": self.n}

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
        return Calibration(a, b, r, int(d.get("n", 0)))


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
