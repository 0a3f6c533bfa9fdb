"""One small timing helper: named stage timers that accumulate wall time in nanoseconds."""

from __future__ import annotations

import time
from collections import defaultdict
from contextlib import contextmanager
from dataclasses import dataclass, field


@dataclass
class StageTimer:
    """Accumulates per-stage wall times. ``with timer.stage("detect"): ...``."""

    totals_ns: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    counts: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    last_ns: dict[str, int] = field(default_factory=dict)

    @contextmanager
    def stage(self, name: str):
        t0 = time.perf_counter_ns()
        try:
            yield
        finally:
            dt = time.perf_counter_ns() - t0
            self.totals_ns[name] += dt
            self.counts[name] += 1
            self.last_ns[name] = dt

    def mean_s(self, name: str) -> float:
        n = self.counts.get(name, 0)
        return self.totals_ns.get(name, 0) / n / 1e9 if n else 0.0

    def summary(self) -> dict[str, dict[str, float]]:
        return {
            k: {"count": self.counts[k], "total_s": self.totals_ns[k] / 1e9, "mean_s": self.mean_s(k)}
            for k in sorted(self.totals_ns)
        }


@contextmanager
def timed():
    """``with timed() as t: ...`` then ``t.ns`` / ``t.s`` hold the elapsed wall time."""

    class _T:
        ns = 0

        @property
        def s(self) -> float:
            return self.ns / 1e9

    t = _T()
    t0 = time.perf_counter_ns()
    try:
        yield t
    finally:
        t.ns = time.perf_counter_ns() - t0
