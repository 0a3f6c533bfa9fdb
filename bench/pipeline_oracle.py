"""Ground-truth detections for the closed-loop benchmarks (``--oracle``): an ablation that measures the
rest of the pipeline (mapping, language, policy, executive) apart from the trained detectors.

The bank reports what the renderer says is visible (boxes and pixel counts from the simulator's
ground truth) for the detectors asked for, with the trained bank's names and costs, so AP still runs
only the instruction's detectors. Frames are matched to their truth by image hash, which also holds for
keyframes re-decoded during re-analysis (PNG is lossless).
"""

from __future__ import annotations

import hashlib

import numpy as np

from toolkit.messages import Detection

MIN_PIXELS = 60


class OracleBank:
    def __init__(self, bank) -> None:
        self.detectors = bank.detectors
        self.truth: dict[str, dict] = {}

    @property
    def names(self):
        return tuple(d.name for d in self.detectors)

    def register(self, frame) -> None:
        if frame.ground_truth is not None:
            self.truth[_key(frame.rgb)] = frame.ground_truth

    def detect(self, rgb, names, depth=None):
        gt = self.truth.get(_key(rgb))
        if not gt:
            return []
        by = {d.name: d for d in self.detectors}
        want = {c for n in names for c in by[n].classes}
        return [Detection(v["class"], tuple(float(b) for b in v["box"]), 0.95, v["class"]) for v in gt["visible"]
                if v["class"] in want and v["pixels"] >= MIN_PIXELS]


class OracleSim:
    """The Simulator, registering each rendered frame's truth with the oracle bank."""

    def __init__(self, sim, bank: OracleBank) -> None:
        self.sim, self.bank = sim, bank

    def __getattr__(self, name):
        return getattr(self.sim, name)

    def frame(self):
        f = self.sim.frame()
        self.bank.register(f)
        return f


def _key(rgb) -> str:
    return hashlib.sha1(np.ascontiguousarray(rgb).tobytes()).hexdigest()


def oracle_run_kwargs(world, config):
    """``run_closed_loop`` keyword arguments for an oracle-perception run of ``world``."""
    from toolkit.perception.bank import DetectorBank
    from toolkit.pipeline.core import Pipeline
    from toolkit.sim.simulator import Simulator

    bank = OracleBank(DetectorBank.load())
    sim = OracleSim(Simulator(world, seed=config.seed, width=config.image_width, height=config.image_height), bank)

    def factory(cfg, w, view):
        return Pipeline(cfg, w.bounds, bank=bank, sensing_range=cfg.sensing_range_m or w.sensing_range, view=view)

    return {"simulator": sim, "pipeline_factory": factory}
