"""Memory and step time of the live pipeline over a long run, in one process: pose window on against off.

    .venv/bin/python -m bench.live_memory [--cycles 400] [--window 120] [--keyframes 24] [--heap]

The live node's ``Pipeline`` (``live.node.make_pipeline``, the node's ``decide``) stepped on the indoor
world's simulator in this process, no transport: the soak's instructions in turn, each decision's
commands driven on the simulator, a new instruction when a task ends or after 60 cycles. Run twice
from the same start: ``pose_window`` 0 (every pose node kept, the closed loop's default) and
``--window`` (the live run's default). Per cycle: the process's RSS, with ``--heap`` the Python heap
(tracemalloc, which slows the step several times over), the step's wall and CPU time and its stages, the map's pose nodes and distinct metric layers. Printed
side by side: the RSS slope and the Python heap over the second half of each run (after the
keyframe store, ``--keyframes``, is full), the step's p50/p99 in each half, the pose nodes at the end.
Writes bench/results/live_memory.json.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

from toolkit.atomic import write_json_atomic

OUT = Path(__file__).resolve().parent / "results" / "live_memory.json"
TASKS = ("go to the chair", "go to the box", "pick up the crackers box inside the box", "go to the table")
TASK_CYCLES = 60  # a task that has not ended by then makes way for the next (the soak keeps moving)


def next_task(pipe, sim, task, k: int):
    """The soak's rotation: ``task`` while it has cycles left, else the ``k``-th of ``TASKS`` instructed
    now; returns the task and the next ``k``."""
    from toolkit.live.node import TaskState
    from toolkit.replay.metrics import TaskRecord

    if task is not None and task.record.cycles < TASK_CYCLES:
        return task, k
    text = TASKS[k % len(TASKS)]
    pipe.instruct(text, sim.clock_ns)
    return TaskState(text, TaskRecord(text), sim.clock_ns), k + 1


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 1e6


def pose_nodes(pipe) -> tuple[int, int, int]:
    """(distinct metric layers, largest pose-node count in the graph, poses marginalized by that layer)."""
    layers = {id(p.layer): p.layer for p in pipe.map.particles}.values()
    big = max(layers, key=lambda lay: len(lay.node_ids))
    return len(layers), len(big.node_ids), big.marginalized


def run(window: int, cycles: int, keyframes: int, heap: bool = False) -> dict:
    from toolkit.config import RunConfig
    from toolkit.live.node import decide, make_pipeline
    from toolkit.planning.controller import Controller
    from toolkit.planning.executive import Executive
    from toolkit.sim.simulator import Simulator
    from toolkit.sim.world import load_world

    world = load_world("indoor-controlled")
    cfg = RunConfig(mode="ap", keyframe_capacity=keyframes, pose_window=window)
    sim = Simulator(world, seed=0)
    pipe = make_pipeline(cfg, world.bounds, world.sensing_range)
    gc.collect()
    gc.freeze()  # as the live node does once the pipeline is built
    ex = Executive(pipe.grid, Controller(max_step_m=cfg.speed_limit_m_per_cycle), bumps=pipe.bumps)
    rows, k, task = [], 0, None
    if heap:
        tracemalloc.start()
    try:
        for c in range(cycles):
            task, k = next_task(pipe, sim, task, k)
            frame = sim.frame()
            w0, c0 = time.perf_counter(), time.process_time()
            res = pipe.step(frame)
            step_s, step_cpu = time.perf_counter() - w0, time.process_time() - c0
            task.record.cycles += 1
            dec = decide(pipe, ex, task, res, frame)
            for cmd in dec.commands:
                sim.advance(cmd.v_mps, cmd.w_radps, cmd.dt_s)
            sim.advance(0.0, 0.0, max(step_s, 0.05))
            if dec.arm:
                task = None
            layers, nodes, marg = pose_nodes(pipe)
            rows.append({"cycle": c, "rss_mb": rss_mb(), "heap_mb": tracemalloc.get_traced_memory()[0] / 1e6 if heap else 0.0,
                         "step_s": step_s, "step_cpu_s": step_cpu, "layers": layers, "pose_nodes": nodes, "marginalized": marg,
                         "keyframes": len(pipe.map.keyframes),
                         "timings_s": {n: round(v, 5) for n, v in res.timings_s.items()}})
    finally:
        if heap:
            tracemalloc.stop()
        pipe.close()
    return summarize(window, rows, keyframes)


def _slope_per_100(rows, key: str) -> float:
    x = np.array([r["cycle"] for r in rows], float)
    y = np.array([r[key] for r in rows], float)
    return float(np.polyfit(x, y, 1)[0] * 100) if len(rows) > 2 else float("nan")


def summarize(window: int, rows: list[dict], keyframes: int) -> dict:
    full = next((r["cycle"] for r in rows if r["keyframes"] >= keyframes), len(rows))
    half = len(rows) // 2
    second = rows[max(half, full):]
    first_steps = [r["step_s"] for r in rows[:half]]
    second_steps = [r["step_s"] for r in rows[half:]]
    stages = sorted({n for r in rows for n in r["timings_s"]})
    return {
        "pose_window": window, "cycles": len(rows), "keyframe_store_full_at_cycle": full,
        "rss_mb_start": rows[0]["rss_mb"], "rss_mb_end": rows[-1]["rss_mb"],
        "rss_mb_per_100_cycles_second_half": _slope_per_100(second, "rss_mb"),
        "heap_mb_per_100_cycles_second_half": _slope_per_100(second, "heap_mb"),
        "heap_mb_end": rows[-1]["heap_mb"],
        "pose_nodes_end": rows[-1]["pose_nodes"], "pose_nodes_max": max(r["pose_nodes"] for r in rows),
        "marginalized_end": rows[-1]["marginalized"], "layers_max": max(r["layers"] for r in rows),
        "step_p50_first_half_s": float(np.median(first_steps)), "step_p99_first_half_s": float(np.percentile(first_steps, 99)),
        "step_p50_second_half_s": float(np.median(second_steps)), "step_p99_second_half_s": float(np.percentile(second_steps, 99)),
        "step_cpu_s_total": float(sum(r["step_cpu_s"] for r in rows)),
        "stage_p50_second_half_s": {n: float(np.median([r["timings_s"].get(n, 0.0) for r in rows[half:]])) for n in stages},
        "stage_p99_second_half_s": {n: float(np.percentile([r["timings_s"].get(n, 0.0) for r in rows[half:]], 99)) for n in stages},
        "rows": [{k: v for k, v in r.items() if k != "timings_s"} for r in rows[:: max(1, len(rows) // 200)]],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=400)
    ap.add_argument("--window", type=int, default=120, help="the bounded run's pose_window (default 120, the live run's)")
    ap.add_argument("--keyframes", type=int, default=24, help="keyframe_capacity of both runs (default 24, as the soak)")
    ap.add_argument("--heap", action="store_true", help="trace the Python heap too (tracemalloc: much slower steps)")
    args = ap.parse_args(argv)
    t0, c0 = time.monotonic(), time.process_time()
    doc = {"cycles": args.cycles, "heap": args.heap, "runs": {}}
    for w in (0, args.window):
        r = doc["runs"][str(w)] = run(w, args.cycles, args.keyframes, args.heap)
        heap = f" (Python heap {r['heap_mb_per_100_cycles_second_half']:+.3f})" if args.heap else ""
        print(f"pose_window {w:>4}: RSS {r['rss_mb_start']:.0f} -> {r['rss_mb_end']:.0f} MB, second half "
              f"{r['rss_mb_per_100_cycles_second_half']:+.2f} MB/100 cycles{heap}; pose nodes at the end {r['pose_nodes_end']} "
              f"(max {r['pose_nodes_max']}, {r['marginalized_end']} marginalized, up to {r['layers_max']} layers); step p50/p99 "
              f"{r['step_p50_first_half_s'] * 1e3:.0f}/{r['step_p99_first_half_s'] * 1e3:.0f} ms first half, "
              f"{r['step_p50_second_half_s'] * 1e3:.0f}/{r['step_p99_second_half_s'] * 1e3:.0f} ms second; "
              f"map p50 {r['stage_p50_second_half_s'].get('map', 0) * 1e3:.1f} ms", flush=True)
    a, b = doc["runs"]["0"], doc["runs"][str(args.window)]
    doc["rss_slope_ratio_bounded_over_unbounded"] = (b["rss_mb_per_100_cycles_second_half"] / a["rss_mb_per_100_cycles_second_half"]
                                                     if a["rss_mb_per_100_cycles_second_half"] else None)
    doc["wall_s"], doc["cpu_s"] = round(time.monotonic() - t0, 1), round(time.process_time() - c0, 1)
    print(f"bounded/unbounded RSS slope {doc['rss_slope_ratio_bounded_over_unbounded']}; "
          f"{doc['wall_s']:.0f} s wall, {doc['cpu_s']:.0f} s CPU (a loaded machine stretches the wall time)")
    write_json_atomic(OUT, doc)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
