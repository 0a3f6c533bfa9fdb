"""Open-loop replay: an ingested dataset's frames through the pipeline, instructions at their times.

The perception loop runs at ``perception_hz`` of log time (a robot's loop runs slower than its
15 Hz camera; 0 means every frame): a frame is taken when at least 1/hz has passed in log time since
the last one taken; frames in between are not decoded. With ``realtime`` the frames are paced by
their stamps against the wall clock, and a frame whose time has already passed when the pipeline is
free is dropped and counted. Task times do not apply (nothing moves the robot).
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass
from typing import Any

from ..config import RunConfig
from ..errors import ConfigError
from ..progress import progress_bar
from .metrics import RunMetrics, TaskRecord
from .results import run_entry

_INSTR = re.compile(r"^\s*t\s*=\s*([0-9]*\.?[0-9]+)\s*:\s*(.+)$")


def parse_instruction(spec: str) -> tuple[float, str]:
    """``"t=2.5:retrieve the ball"`` -> (2.5, "retrieve the ball"); seconds from the dataset's first frame."""
    m = _INSTR.match(spec)
    if not m:
        raise ConfigError(f"--instruction {spec!r}: expected \"t=SECONDS:TEXT\", "
                          "e.g. \"t=2.0:retrieve the ball inside the box\"")
    return float(m.group(1)), m.group(2).strip()


@dataclass
class ReplayRun:
    mode: str
    metrics: RunMetrics
    entry: dict[str, Any]
    wall_s: float
    log_s: float


def dataset_bounds(ds, margin: float) -> tuple[float, float, float, float]:
    world = ds.world()
    if world is not None:
        return tuple(world.bounds)
    raise ConfigError("the dataset holds no /sim/world; pass --bounds XMIN,YMIN,XMAX,YMAX for the map area")


def replay(ds, config: RunConfig, *, instructions: list[tuple[float, str]] | None = None, bounds=None,
           perception_hz: float = 3.0, realtime: bool = False, logger=None, quiet: bool = True,
           pipeline_factory=None, limit: int | None = None, dataset_path: str = "") -> ReplayRun:
    from ..pipeline.core import Pipeline

    world = ds.world()
    sensing = config.sensing_range_m or (world.sensing_range if world is not None else 4.5)
    bounds = tuple(bounds) if bounds is not None else dataset_bounds(ds, sensing)
    if pipeline_factory is None:
        pipe = Pipeline(config, bounds, sensing_range=sensing)
    else:
        pipe = pipeline_factory(config, bounds)
    metrics = RunMetrics(config.mode)
    # (stamp_ns, text) from the dataset, or (seconds after the first frame, text) from the caller
    stamped = [(int(s), text) for s, text in ds.instructions()] if instructions is None else []
    offsets = sorted(instructions) if instructions is not None else []
    if not stamped and not offsets:
        raise ConfigError("no instructions: the dataset holds none; pass --instruction \"t=SECONDS:TEXT\"")
    pending: list[tuple[int, str]] = []
    period_ns = int(1e9 / perception_hz) if perception_hz > 0 else 0
    first_ns = 0
    last_taken = None
    wall0 = time.perf_counter()
    last_ns = None
    last_logged = None
    total = len(ds) if limit is None else min(len(ds), limit)
    with progress_bar(f"replay {config.mode.upper()}", total, quiet=quiet, unit="frames") as advance:
        for i, frame in enumerate(ds.frames()):
            if limit is not None and i >= limit:
                break
            advance(1)
            stamp = int(frame.stamp_ns)
            if i == 0:
                first_ns = stamp
                pending = stamped + [(first_ns + int(t * 1e9), text) for t, text in offsets]
            last_ns = stamp
            while pending and pending[0][0] <= stamp:
                s, text = pending.pop(0)
                metrics.tasks.append(TaskRecord(text, start_s=(s - first_ns) / 1e9))
                ires = pipe.instruct(text, s)
                metrics.reanalysis_s += ires.reanalysis_s
                if logger is not None:
                    logger.log_text((s - first_ns) / 1e9, f"instruction: {text!r} -> detectors {list(ires.detectors)}")
            if pipe.grounding is None:
                continue  # nothing to do before the first instruction
            if period_ns and last_taken is not None and stamp - last_taken < period_ns:
                continue
            if realtime:
                due = (stamp - first_ns) / 1e9
                late = time.perf_counter() - wall0 - due
                if late > (period_ns / 1e9 if period_ns else 0.0):
                    metrics.dropped_frames += 1
                    continue
                if late < 0:
                    time.sleep(-late)
            last_taken = stamp
            res = pipe.step(frame)
            metrics.on_step(res)
            if logger is not None:
                t_s = (stamp - first_ns) / 1e9
                logger.log_step(t_s, frame, res, hypotheses=res.hypotheses, robot_pose=res.robot_pose)
                b = res.behavior
                key = (b.type, b.target) if b else None
                if b is not None and key != last_logged:
                    guess = "?" if b.target_is_predicted else ""
                    logger.log_text(t_s, f"behavior: {b.type}({b.target_class} {b.target}{guess}) "
                                         f"p={b.probability:.2f}")
                last_logged = key
    wall = time.perf_counter() - wall0
    pipe.close()
    log_s = (last_ns - first_ns) / 1e9 if last_ns is not None else 0.0
    counts = {"frames_processed": metrics.frames, "dropped_frames": metrics.dropped_frames, "log_s": log_s,
              "wall_s": wall, "speedup": (log_s / wall) if wall > 0 else None, "perception_hz": perception_hz,
              "realtime": realtime, "behavior_worlds": metrics.behavior_worlds}
    entry = run_entry("replay", config, metrics, pipe, world=world.name if world is not None else None,
                      dataset=dataset_path, counts=counts)
    return ReplayRun(config.mode, metrics, entry, wall, log_s)
