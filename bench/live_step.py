"""The live step's time and spread: the step as the live node runs it against the step doing all its work.

    .venv/bin/python -m bench.live_step [--cycles 300] [--window 120]

Two ``Pipeline`` objects built as the live node builds them (``live.node.make_pipeline``, pose window
on) step the same simulator frames of the indoor world in one process, in alternating order, the
soak's instructions in turn, driven by the first one's decisions:

- **all in the step**: every world's behaviors inferred on its own, nothing remembered from earlier
  cycles, the detectors run after scan matching, and the map's upkeep (the new keyframe's PNG, the
  pose window's marginalization) done inside the step;
- **live**: worlds equal in what grounding reads inferred once per step (``Pipeline._behaviors``) and
  the behaviors of a world signature the grounder answered before taken from its memory
  (``nlu.grounder``), the detectors beside scan matching (``Pipeline.step``), and the upkeep after the
  step (``live.node.map_upkeep``, where the node calls it once the command is out).

Both must make the same decision on every frame (checked: the bench fails otherwise). Per step the
process's CPU time (all its threads: the live step's detectors run on one of its own) and the wall
time, p50/p90/p99 and the ratio live / all-in-step; CPU time is what a loaded machine distorts least.
Writes bench/results/live_step.json.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
from pathlib import Path

import numpy as np

from toolkit.atomic import write_json_atomic

OUT = Path(__file__).resolve().parent / "results" / "live_step.json"


def _all_worlds(pipe):
    """The step before: each world's behaviors inferred on its own, nothing remembered."""
    def behaviors(grounding, hyps):
        return [(h, pipe.grounder.infer_behaviors(grounding, h)) for h in hyps]

    return behaviors


class _Inline:
    """An executor that runs the job at once: the detectors after scan matching, in the step's thread."""

    def submit(self, fn, *args):
        from concurrent.futures import Future

        f: Future = Future()
        f.set_result(fn(*args))
        return f


def main(argv=None) -> int:
    from bench.live_memory import TASK_CYCLES, TASKS
    from toolkit.config import RunConfig
    from toolkit.live.node import TaskState, decide, make_pipeline, map_upkeep
    from toolkit.planning.controller import Controller
    from toolkit.planning.executive import Executive
    from toolkit.replay.metrics import TaskRecord
    from toolkit.sim.simulator import Simulator
    from toolkit.sim.world import load_world

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=300)
    ap.add_argument("--window", type=int, default=120, help="pose_window of both (default 120, the live run's)")
    args = ap.parse_args(argv)
    world = load_world("indoor-controlled")
    cfg = RunConfig(mode="ap", keyframe_capacity=24, pose_window=args.window)
    sim = Simulator(world, seed=0)
    pipes = {"all_in_step": make_pipeline(cfg, world.bounds, world.sensing_range),
             "live": make_pipeline(cfg, world.bounds, world.sensing_range)}
    pipes["all_in_step"]._behaviors = _all_worlds(pipes["all_in_step"])  # type: ignore[method-assign]
    pipes["all_in_step"]._overlap = _Inline  # type: ignore[method-assign,assignment]
    gc.collect()
    gc.freeze()
    exs = {k: Executive(p.grid, Controller(max_step_m=cfg.speed_limit_m_per_cycle), bumps=p.bumps) for k, p in pipes.items()}
    cpu: dict[str, list[float]] = {k: [] for k in pipes}
    wall: dict[str, list[float]] = {k: [] for k in pipes}
    t0, c0 = time.monotonic(), time.process_time()
    tasks: dict[str, TaskState | None] = {k: None for k in pipes}
    k_task = 0
    for c in range(args.cycles):
        if tasks["live"] is None or tasks["live"].record.cycles >= TASK_CYCLES:
            text = TASKS[k_task % len(TASKS)]
            k_task += 1
            for k, p in pipes.items():
                p.instruct(text, sim.clock_ns)
                tasks[k] = TaskState(text, TaskRecord(text), sim.clock_ns)
        frame = sim.frame()
        decs = {}
        for k in (list(pipes) if c % 2 else list(pipes)[::-1]):
            p, task = pipes[k], tasks[k]
            assert task is not None
            w0, t_cpu = time.perf_counter(), time.process_time()
            res = p.step(frame)
            cpu_s, wall_s = time.process_time() - t_cpu, time.perf_counter() - w0
            task.record.cycles += 1
            decs[k] = dec = decide(p, exs[k], task, res, frame)
            w0, t_cpu = time.perf_counter(), time.process_time()
            map_upkeep(p)  # both at the same point, so that both maps stay the same
            if k == "all_in_step":  # ... but charged to the step here, as when the step did it
                cpu_s += time.process_time() - t_cpu
                wall_s += time.perf_counter() - w0
            cpu[k].append(cpu_s)
            wall[k].append(wall_s)
            if dec.arm:
                tasks[k] = None
        a, b = decs["all_in_step"], decs["live"]
        if (a.commands, a.status, a.arm) != (b.commands, b.status, b.arm):
            raise SystemExit(f"cycle {c}: the two steps decided differently: {a.status} vs {b.status}")
        for cmd in b.commands:
            sim.advance(cmd.v_mps, cmd.w_radps, cmd.dt_s)
        sim.advance(0.0, 0.0, 0.05)
    for p in pipes.values():
        p.close()
    skip = min(20, args.cycles // 10)  # the first steps pay for code paths run once

    def stats(v):
        x = np.asarray(v[skip:]) * 1e3
        return {f"p{q}_ms": float(np.percentile(x, q)) for q in (50, 90, 99)} | {"mean_ms": float(x.mean()), "max_ms": float(x.max())}

    doc = {"cycles": args.cycles, "pose_window": args.window, "same_decisions": True,
           "cpu": {k: stats(v) for k, v in cpu.items()}, "wall": {k: stats(v) for k, v in wall.items()}}
    for kind in ("cpu", "wall"):
        a, b = doc[kind]["all_in_step"], doc[kind]["live"]
        doc[kind]["ratio_live_over_all_in_step"] = {q: b[q] / a[q] for q in a}
        print(f"step {kind:4s}: all in the step p50/p90/p99 {a['p50_ms']:.1f}/{a['p90_ms']:.1f}/{a['p99_ms']:.1f} ms, "
              f"live {b['p50_ms']:.1f}/{b['p90_ms']:.1f}/{b['p99_ms']:.1f} ms; ratio p50 "
              f"{b['p50_ms'] / a['p50_ms']:.2f}, p99 {b['p99_ms'] / a['p99_ms']:.2f}", flush=True)
    doc["wall_s"], doc["cpu_s"] = round(time.monotonic() - t0, 1), round(time.process_time() - c0, 1)
    print(f"{args.cycles} cycles, same decisions on every one; {doc['wall_s']:.0f} s wall, {doc['cpu_s']:.0f} s CPU")
    write_json_atomic(OUT, doc)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
