"""The live step's CPU time per stage, its slowest tenth, and a digest of every decision, to compare two trees.

    .venv/bin/python -m bench.live_step_tail [--cycles 300] [--mode ap] [--digest OUT.json]
    .venv/bin/python -m bench.live_step_tail --compare BEFORE.json AFTER.json

One ``Pipeline`` built as the live node builds it (``live.node.make_pipeline``, pose window 120) steps the
indoor world's simulator frames in one process, the soak's instructions in turn, driving the simulator
with its own decisions (``live.node.decide``, the map's upkeep after each step as the node does it).
Per step the main thread's CPU time and the stages' wall times (``StepResult.timings_s``; the map stage
runs in this thread, so they are its CPU time too on an idle core); printed: the step's CPU p50 / p90 /
p99 / mean, the mean of the slowest tenth, and each stage's mean over all steps and over the slowest
tenth. ``--digest`` also writes, per step, a hash of what the step decided and left in the map: every
particle's weight and layer (means, covariances, existence, slot arrays, class evidence, pose), its
hypotheses, the detections, observations, behavior and worlds. Run it from two checkouts (``cd`` into
each, so that ``toolkit`` is that tree's) and ``--compare`` the two files: the same hashes on every step
mean the same decisions bit for bit.
"""

from __future__ import annotations

import argparse
import gc
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np

STAGES = ("detect", "lift", "map", "hypotheses", "occupancy", "obstacles", "behavior", "policy")


def _digest(pipe, res) -> str:
    h = hashlib.sha1()
    for p in pipe.map.particles:
        h.update(repr(p.log_w).encode())
        lay = p.layer
        for a in (lay.mean, lay.cov, lay.exist, lay.slot_logmiss, lay.slot_sector, lay.alpha, lay.last_est):
            h.update(np.ascontiguousarray(a).tobytes())
        for q in p.predicted:
            h.update(q.id.encode())
            h.update(np.asarray(q.mean).tobytes())
            h.update(repr(q.logmiss).encode())
    h.update(repr([(d.class_name, d.score, tuple(d.box)) for d in res.detections]).encode())
    for o in res.observations:
        for a in (o.centroid, o.extent, o.covariance):
            h.update(np.asarray(a, dtype=float).tobytes())
    b = res.behavior
    h.update(repr(None if b is None else (b.type, b.target, b.probability, b.goal)).encode())
    h.update(repr([(w.weight, w.robot_pose.translation, w.robot_pose.rotation) for w in res.hypotheses]).encode())
    return h.hexdigest()


def compare(a_path: Path, b_path: Path) -> int:
    a, b = (json.loads(Path(p).read_text())["digests"] for p in (a_path, b_path))
    n = min(len(a), len(b))
    diff = [i for i in range(n) if a[i] != b[i]]
    if len(a) != len(b):
        print(f"different lengths: {len(a)} and {len(b)} steps")
    if diff:
        print(f"{len(diff)} of {n} steps differ, the first at step {diff[0]}")
        return 1
    print(f"same decisions and map state on all {n} steps")
    return 0 if len(a) == len(b) else 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=300)
    ap.add_argument("--mode", choices=("ap", "ep"), default="ap")
    ap.add_argument("--window", type=int, default=120, help="pose_window (default 120, the live run's)")
    ap.add_argument("--digest", type=Path, help="write the per-step hashes (and the timings) here")
    ap.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"), help="compare two --digest files")
    args = ap.parse_args(argv)
    if args.compare:
        return compare(*args.compare)
    if args.cycles < 30:
        print("live_step_tail: error: --cycles must be at least 30", file=sys.stderr)
        return 2
    from bench.live_memory import next_task
    from toolkit.config import RunConfig
    from toolkit.live.node import decide, make_pipeline, map_upkeep
    from toolkit.planning.controller import Controller
    from toolkit.planning.executive import Executive
    from toolkit.sim.simulator import Simulator
    from toolkit.sim.world import load_world

    import toolkit

    world = load_world("indoor-controlled")
    cfg = RunConfig(mode=args.mode, pose_window=args.window)
    sim = Simulator(world, seed=0)
    pipe = make_pipeline(cfg, world.bounds, world.sensing_range)
    gc.collect()
    gc.freeze()
    ex = Executive(pipe.grid, Controller(max_step_m=cfg.speed_limit_m_per_cycle), bumps=pipe.bumps)
    cpu: list[float] = []
    stages: list[dict[str, float]] = []
    digests: list[str] = []
    task = None
    k = 0
    t0, c0 = time.monotonic(), time.process_time()
    for _ in range(args.cycles):
        task, k = next_task(pipe, sim, task, k)
        frame = sim.frame()
        tc = time.thread_time()
        res = pipe.step(frame)
        cpu.append(time.thread_time() - tc)
        stages.append({s: float(res.timings_s.get(s, 0.0)) for s in STAGES})
        task.record.cycles += 1
        dec = decide(pipe, ex, task, res, frame)
        map_upkeep(pipe)
        if args.digest is not None:
            digests.append(_digest(pipe, res))
        if dec.arm:
            task = None
        for cmd in dec.commands:
            sim.advance(cmd.v_mps, cmd.w_radps, cmd.dt_s)
        sim.advance(0.0, 0.0, 0.05)
    pipe.close()
    skip = min(20, args.cycles // 10)  # the first steps pay for code paths run once
    x = np.asarray(cpu[skip:]) * 1e3
    slow = np.argsort(x)[-max(1, len(x) // 10):]
    st = stages[skip:]
    doc = {"toolkit": str(Path(toolkit.__file__).parent), "mode": args.mode, "cycles": args.cycles, "pose_window": args.window,
           "step_cpu_ms": {"p50": float(np.percentile(x, 50)), "p90": float(np.percentile(x, 90)), "p99": float(np.percentile(x, 99)),
                           "mean": float(x.mean()), "slowest_tenth_mean": float(x[slow].mean())},
           "stage_ms": {s: {"mean": float(np.mean([r[s] for r in st]) * 1e3), "slowest_tenth": float(np.mean([st[i][s] for i in slow]) * 1e3)}
                        for s in STAGES},
           "wall_s": round(time.monotonic() - t0, 1), "cpu_s": round(time.process_time() - c0, 1)}
    c = doc["step_cpu_ms"]
    print(f"{doc['toolkit']}: {args.mode.upper()} step CPU p50/p90/p99/mean {c['p50']:.1f}/{c['p90']:.1f}/{c['p99']:.1f}/{c['mean']:.1f} ms, "
          f"slowest tenth {c['slowest_tenth_mean']:.1f} ms")
    print("  stage mean / slowest tenth (ms): " + ", ".join(f"{s} {v['mean']:.1f}/{v['slowest_tenth']:.1f}" for s, v in doc["stage_ms"].items()))
    print(f"  {doc['wall_s']:.0f} s wall, {doc['cpu_s']:.0f} s CPU")
    if args.digest is not None:
        from toolkit.atomic import write_json_atomic

        write_json_atomic(args.digest, {**doc, "digests": digests})
        print(f"wrote {args.digest}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
