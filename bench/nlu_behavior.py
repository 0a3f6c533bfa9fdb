"""Benchmark of the language models: behavior inference time per world hypothesis for 6, 12, 24, 48 and
96 objects (median over the paper's commands, and how it grows), model loading time, and training time
of all three models on the augmented corpus. Writes bench/results/nlu_behavior.json.

Run: .venv/bin/python -m bench.nlu_behavior [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from toolkit.atomic import write_json_atomic
from toolkit.classes import CLASS_NAMES
from toolkit.messages import WorldHypothesis, WorldObject, WorldRelation
from toolkit.transforms import Transform

SIZES = (6, 12, 24, 48, 96)
COMMANDS = ("retrieve the ball inside the box", "pick up the crackers box inside the box", "go to the crackers box")


def random_world(n: int, rng: np.random.Generator) -> WorldHypothesis:
    """n objects: a third of them in containers (a ball and a crackers box always among them), some hypothesized."""
    objs: list[WorldObject] = []
    rels: list[WorldRelation] = []
    while len(objs) < n:
        k = len(objs)
        x, y = rng.uniform(0.5, 12), rng.uniform(-6, 6)
        if n - k >= 2 and (k % 3 == 0):
            inner = ("ball", "crackers_box")[(k // 3) % 2]
            objs.append(WorldObject(f"box_{k}", "box", (x, y, 0.175), (0.5, 0.4, 0.35), is_predicted=bool(rng.random() < 0.2)))
            objs.append(WorldObject(f"{inner}_{k + 1}", inner, (x, y, 0.08), (0.12, 0.12, 0.12), is_predicted=objs[-1].is_predicted))
            rels.append(WorldRelation(f"{inner}_{k + 1}", "inside", f"box_{k}"))
        else:
            c = CLASS_NAMES[int(rng.integers(len(CLASS_NAMES)))]
            objs.append(WorldObject(f"{c}_{k}", c, (x, y, 0.2), (0.3, 0.3, 0.4)))
    return WorldHypothesis(tuple(objs[:n]), tuple(r for r in rels if int(r.subject.rsplit("_", 1)[1]) < n), 1.0, Transform())


def time_behaviors(grounder, groundings, world, repeats: int) -> float:
    for g in groundings:
        grounder.infer_behaviors(g, world)  # warm
    ts = []
    for _ in range(repeats):
        for g in groundings:
            t0 = time.perf_counter_ns()
            grounder.infer_behaviors(g, world)  # the inference itself, not the grounder's memory of it
            ts.append(time.perf_counter_ns() - t0)
    return statistics.median(ts) / 1e6


def cold_load_ms(models: str | None) -> float:
    """Import the grounder and load all models in a fresh process (numpy already imported, as in the
    pipeline): the median of three runs."""
    import subprocess

    code = (
        "import time, numpy; t = time.perf_counter(); from toolkit.nlu.grounder import Grounder; "
        f"Grounder.load({models!r}); print((time.perf_counter() - t) * 1e3)"
    )
    runs = [float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout) for _ in range(3)]
    return statistics.median(runs)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repeats, skip the training measurement")
    ap.add_argument("--models", default=None)
    args = ap.parse_args(argv)
    from toolkit.nlu.grounder import Grounder

    load_ms = cold_load_ms(args.models)
    t0 = time.perf_counter()
    grounder = Grounder.load(args.models)
    load_warm_ms = (time.perf_counter() - t0) * 1e3
    groundings = [grounder.ground(c) for c in COMMANDS]
    rng = np.random.default_rng(0)
    repeats = 30 if args.quick else 200
    per_size = {}
    for n in SIZES:
        worlds = [random_world(n, rng) for _ in range(3)]
        per_size[n] = statistics.median(time_behaviors(grounder, groundings, w, repeats // 3 + 1) for w in worlds)
    xs = np.array(SIZES, float)
    ys = np.array([per_size[n] for n in SIZES])
    slope, icpt = np.polyfit(xs, ys, 1)
    r2 = 1 - ((ys - (slope * xs + icpt)) ** 2).sum() / ((ys - ys.mean()) ** 2).sum()
    loglog = float(np.polyfit(np.log(xs), np.log(ys), 1)[0])
    result = {
        "behavior_ms_per_world_median": {str(n): round(per_size[n], 4) for n in SIZES},
        "ratio_96_to_6": round(per_size[96] / per_size[6], 2),
        "ratio_48_to_24": round(per_size[48] / per_size[24], 2),
        "linear_fit_ms": {"slope_per_object": round(float(slope), 5), "intercept": round(float(icpt), 4), "r2": round(float(r2), 4)},
        "log_log_exponent": round(loglog, 3),
        "paper_ms_per_world": {"AP controlled": 20, "EP controlled": 35},
        "speedup_vs_paper_24_objects": round(20 / per_size[24], 1),
        "model_load_ms": {"fresh_process_imports_and_files": round(load_ms, 1), "files_only": round(load_warm_ms, 1)},
        "commands": list(COMMANDS),
        "load_average_1min_at_timing": round(__import__("os").getloadavg()[0], 2),
    }
    if not args.quick:
        from toolkit.nlu.corpus import load_corpus
        from toolkit.nlu.train import train_all

        base = load_corpus()
        with tempfile.TemporaryDirectory() as d:
            t0, c0 = time.perf_counter(), time.process_time()
            rep = train_all(base, d, quiet=True)
            result["training_seconds_all_three_and_parser"] = round(time.perf_counter() - t0, 2)
            result["training_cpu_seconds"] = round(time.process_time() - c0, 2)
            result["load_average_1min"] = round(__import__("os").getloadavg()[0], 2)
            result["training_seconds_per_model"] = {k: round(v["train_seconds"], 2) for k, v in rep["models"].items()}
            result["training_entries"] = rep["training_entries"]
    out = Path(__file__).resolve().parent / "results" / "nlu_behavior.json"
    write_json_atomic(out, result)
    print(f"behavior inference per world, median over {len(COMMANDS)} commands (ms):")
    for n in SIZES:
        print(f"  {n:3d} objects  {per_size[n]:.3f} ms   x{per_size[n] / per_size[6]:.2f} of 6 objects")
    print(f"  linear fit r2 {r2:.3f}, slope {slope * 1e3:.2f} us/object; log-log exponent {loglog:.2f}")
    print(f"  24 objects: {20 / per_size[24]:.0f}x faster than the paper's 20 ms (AP controlled)")
    print(f"model loading: {load_ms:.1f} ms in a fresh process (imports + files), {load_warm_ms:.1f} ms files only")
    if "training_seconds_all_three_and_parser" in result:
        print(f"training all three + parser: {result['training_seconds_all_three_and_parser']:.1f} s wall, {result['training_cpu_seconds']:.1f} s CPU, on {result['training_entries']} entries {result['training_seconds_per_model']} (load average {result['load_average_1min']})")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
