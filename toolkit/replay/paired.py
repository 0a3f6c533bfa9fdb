"""Paired AP vs EP comparisons: per-world ratios, medians with bootstrap intervals, re-pricing a run.

AP and EP runs of one world and seed form a pair; the pair's first-task ratio is AP's time over EP's
(both must have finished the task). Over many pairs the summary is the median ratio with a
percentile-bootstrap 95% interval (pairs resampled with replacement, a seeded generator).

``reprice``: under a modeled clock the robot's behavior does not depend on what the cycles cost (the
simulator's motion and the pipeline see no wall time), so a run's task time under another profile is
its motion, arm and waiting time plus the other profile's price of the same cycles and re-analysis.
The crossover benchmark re-prices recorded runs this way and checks it against full re-runs.
"""

from __future__ import annotations

import math
import statistics
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from .compute import ComputeProfile

BOOTSTRAP = 10_000


def ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b <= 0 or not (math.isfinite(a) and math.isfinite(b)):
        return None
    return a / b


def bootstrap_median(values: Sequence[float], *, n: int = BOOTSTRAP, seed: int = 0,
                     level: float = 0.95) -> dict[str, float | int | None]:
    """The median of ``values`` and its percentile-bootstrap interval (``level``)."""
    v = np.asarray([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return {"n": 0, "median": None, "lo": None, "hi": None}
    rng = np.random.default_rng(seed)
    meds = np.median(v[rng.integers(0, v.size, size=(n, v.size))], axis=1)
    a = (1.0 - level) / 2
    return {"n": int(v.size), "median": float(np.median(v)), "lo": float(np.quantile(meds, a)),
            "hi": float(np.quantile(meds, 1.0 - a))}


def pair_summary(pairs: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """Success rates and paired ratios over ``pairs`` ({"ap": table1, "ep": table1} each)."""
    pairs = list(pairs)

    def both(t: Mapping[str, Any]) -> bool:
        return bool(t.get("first_task_success") and t.get("second_task_success"))

    out: dict[str, Any] = {"pairs": len(pairs)}
    for m in ("ap", "ep"):
        ok = [both(p[m]) for p in pairs if m in p]
        out[f"{m}_both_tasks"] = sum(ok)
        out[f"{m}_both_tasks_rate"] = sum(ok) / len(ok) if ok else None
        first = [bool(p[m].get("first_task_success")) for p in pairs if m in p]
        out[f"{m}_first_task"] = sum(first)
    for task, key in (("first", "first_task_time_s"), ("second", "second_task_time_s")):
        rs = []
        for p in pairs:
            a, e = p.get("ap"), p.get("ep")
            if a is None or e is None or not (a.get(f"{task}_task_success") and e.get(f"{task}_task_success")):
                continue
            r = ratio(a.get(key), e.get(key))
            if r is not None:
                rs.append(r)
        out[f"{task}_task_ap_over_ep"] = bootstrap_median(rs)
    return out


def reprice(task: Mapping[str, Any], old: ComputeProfile, new: ComputeProfile) -> float | None:
    """A task's time (``ClosedLoopRun.ledger()`` task entry, run on ``old``) on profile ``new``."""
    t = task.get("time_s")
    if t is None:
        return None
    t -= float(task["compute_s"])
    for frames, dets in task.get("reanalysis", ()):
        t -= old.reanalysis_s(frames, dets)
        t += new.reanalysis_s(frames, dets)
    for key, n in task["detector_sets"].items():
        t += n * new.cycle_s(tuple(d for d in key.split(",") if d))
    return t


def median_or_none(values: Sequence[float]) -> float | None:
    v = [x for x in values if x is not None]
    return statistics.median(v) if v else None
