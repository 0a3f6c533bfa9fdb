"""Wiring for ``aptk map eval``: dataset frames through the pipeline core with a null policy.

The same ``Pipeline`` as replay and the closed loop (language grounder, AP/EP detector selection,
re-analysis of stored keyframes with only the new detectors, lifter, semantic map), with ``NullPolicy``
(no behaviors): what this reports is what the pipeline's map holds.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterator

import numpy as np

from ..config import RunConfig
from ..errors import ConfigError, DatasetError
from ..messages import Frame
from ..progress import progress_bar
from .config import MapConfig
from .evaluate import run_map_eval, summarize
from .oracle import TruthBank
from .semantic_map import SemanticMap

TRUTH_MIN_PIXELS = 40  # --detections truth: a recorded box counts from this many visible pixels


def _target_for(world, text: str) -> str | None:
    t = " ".join(text.lower().split())
    for task in world.tasks:
        if " ".join(task.text.lower().split()) == t:
            return task.target
    return None


def evaluate_dataset(path, *, mode="ap", instructions=None, particles=10, seed=0, max_frames=None, bank_path=None,
                     quiet=False, detections="bank") -> dict[str, Any]:
    if not Path(path).exists():
        raise DatasetError(f"{path}: no such dataset directory (make one with 'aptk ingest' or 'aptk sim record')")
    try:
        from ..dataset import Dataset
        from ..nlu.grounder import Grounder
        from ..perception.bank import DetectorBank
        from ..perception.lift import Lifter
        from ..pipeline.core import Pipeline
        from ..pipeline.policies import NullPolicy
    except ImportError as e:
        raise ConfigError(f"map eval needs the dataset, perception and language packages: {e}") from None

    ds = Dataset.open(path)
    world = ds.world()
    if world is None:
        raise DatasetError(f"{path}: no ground truth (/sim/world) in this dataset; map eval needs a simulated log")
    if instructions:
        schedule_text = [(0, t) for t in instructions]
    else:
        schedule_text = list(ds.instructions())
        if not schedule_text and world.tasks:
            schedule_text = [(0, world.tasks[0].text)]
    if not schedule_text:
        raise DatasetError(f"{path}: no /instruction messages and no tasks; pass --instruction TEXT")
    if detections == "truth":
        from ..classes import CLASS_NAMES

        truth = TruthBank.per_class(CLASS_NAMES, cost_s=0.0, min_pixels=TRUTH_MIN_PIXELS)
        bank: Any = truth
    else:
        truth, bank = None, DetectorBank.load(bank_path)
    config = RunConfig(mode=mode, particles=particles, seed=seed, sensing_range_m=world.sensing_range).for_environment(world.environment)
    cfg = MapConfig(particles=particles, sensing_range=world.sensing_range, bounds=tuple(world.bounds))
    smap = SemanticMap(cfg, np.random.default_rng(seed))
    pipe = Pipeline(config, world.bounds, grounder=Grounder.load(), bank=bank,
                    lifter=Lifter(max_range=world.sensing_range, size_evidence=bank.size_evidence, verify=bank.checked),
                    semantic_map=smap, policy=NullPolicy())
    schedule = [(int(stamp), text, _target_for(world, text)) for stamp, text in schedule_text]
    n = len(ds) if max_frames is None else min(len(ds), max_frames)

    def frames() -> Iterator[Frame]:
        for f in ds.frames(0, n):
            if truth is not None:
                truth.register(f)
            yield f

    try:
        with progress_bar("mapping", n, quiet=quiet, unit="frames") as advance:
            st = run_map_eval(frames(), pipe, smap, world, schedule, progress=advance)
    finally:
        pipe.close()
    detectors_used: list[str] = []
    mapped_all: set[str] = set()
    for ires in pipe.instructions:
        detectors_used += [d for d in ires.detectors if d not in detectors_used]
        mapped_all |= set(ires.mapped_classes)
    out: dict[str, Any] = {"dataset": str(Path(path)), "mode": mode, "detections": detections,
                           "instructions": [t for _, t in schedule_text], "detectors": detectors_used, "seed": seed}
    out.update(summarize(smap, st, mapped_all))
    out["config"] = cfg.to_dict()
    return out
