"""Measuring detector costs and the thread setting on this machine (``aptk perception profile``).

Each detector's cost is its median wall time per 320x240 frame over real rendered frames. The
runtime setting is chosen by timing the whole bank (exhaustive perception) per frame under each
candidate: one thread, onnxruntime intra-op threads on every core, or a pool of worker threads
with one intra-op thread each. The fastest wins and is written into bank.yaml with the costs.
"""

from __future__ import annotations

import os
import time
from typing import Sequence

import numpy as np

from .bank import DetectorBank, Runtime


def candidate_runtimes(cores: int | None = None) -> list[Runtime]:
    n = max(1, cores or len(os.sched_getaffinity(0)))
    cands = [Runtime(1, 1)]
    if n > 1:
        cands += [Runtime(n, 1), Runtime(1, n)]
    return cands


def time_detector(det, images: Sequence[np.ndarray], repeats: int = 3) -> float:
    det.detect(images[0])  # warm-up: session creation and first-run allocations
    times = []
    for _ in range(repeats):
        for img in images:
            t0 = time.perf_counter()
            det.detect(img)
            times.append(time.perf_counter() - t0)
    return float(np.median(times))


def time_bank(bank: DetectorBank, names: Sequence[str], images: Sequence[np.ndarray], repeats: int = 2) -> float:
    bank.detect(images[0], names)
    times = []
    for _ in range(repeats):
        for img in images:
            t0 = time.perf_counter()
            bank.detect(img, names)
            times.append(time.perf_counter() - t0)
    return float(np.median(times))


def profile_bank(bank: DetectorBank, images: Sequence[np.ndarray], *, repeats: int = 3, log=print) -> dict:
    """Choose the runtime by EP period, then measure each detector's cost under it; updates ``bank``."""
    periods = {}
    for rt in candidate_runtimes():
        bank.set_runtime(rt)
        periods[rt] = time_bank(bank, bank.names, images, repeats=max(1, repeats - 1))
        log(f"runtime intra_op_threads={rt.intra_op_threads} workers={rt.workers}: EP {periods[rt] * 1000:.1f} ms/frame")
    best = min(periods, key=periods.get)
    bank.set_runtime(best)
    costs = {}
    for det in bank.detectors:
        det.cost_s = time_detector(det, images, repeats)
        costs[det.name] = det.cost_s
        log(f"{det.name:14s} {det.cost_s * 1000:7.2f} ms")
    return {
        "runtime": {"intra_op_threads": best.intra_op_threads, "workers": best.workers},
        "ep_period_s": {f"intra{rt.intra_op_threads}_workers{rt.workers}": v for rt, v in periods.items()},
        "costs_s": costs,
    }
