"""AP closed loop over generated worlds: the share that completes both tasks (target >= 90% of 20).

    .venv/bin/python -m bench.pipeline_generated [--seeds 0-19] [--template indoor] [--mode ap] [--compute measured]

Each seed's result is merged into bench/results/pipeline_generated.json, so the sweep can run in parts
(e.g. --seeds 0-9 then --seeds 10-19) within the time a job may take.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from toolkit.atomic import write_json_atomic
from toolkit.config import RunConfig
from toolkit.replay.closed_loop import run_closed_loop
from bench.pipeline_oracle import oracle_run_kwargs
from toolkit.sim.generate import TEMPLATES, generate_world

OUT = Path(__file__).resolve().parent / "results" / "pipeline_generated.json"


def seeds_of(spec: str) -> list[int]:
    out = []
    for part in spec.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b) + 1)) if b else [int(a)]
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-19")
    ap.add_argument("--template", default="indoor", choices=TEMPLATES)
    ap.add_argument("--compute", default="measured", help="the clock: 'measured' or a compute profile (husky-2019)")
    ap.add_argument("--mode", default="ap", choices=("ap", "ep"))
    ap.add_argument("--particles", type=int, default=None)
    ap.add_argument("--oracle", action="store_true", help="ground-truth detections (bench/pipeline_oracle.py): the pipeline apart from the detectors")
    args = ap.parse_args(argv)
    doc = json.loads(OUT.read_text()) if OUT.is_file() else {}
    key = f"{args.template}-{args.mode}" + ("-oracle" if args.oracle else "") + ("" if args.compute == "measured" else f"-{args.compute}")
    runs = doc.setdefault(key, {})
    for seed in seeds_of(args.seeds):
        world = generate_world(seed, args.template)
        n = args.particles or (20 if world.environment == "outdoor" else 10)
        t0 = time.perf_counter()
        cfg = RunConfig(mode=args.mode, particles=n, seed=seed, compute=args.compute)
        run = run_closed_loop(world, cfg, **(oracle_run_kwargs(world, cfg) if args.oracle else {}))
        t = run.entry["table1"]
        ok = bool(t["first_task_success"] and t["second_task_success"])
        runs[str(seed)] = {"world": world.name, "both_tasks": ok, "table1": t, "tasks": run.entry["tasks"],
                           "wall_s": time.perf_counter() - t0}
        ft = t["first_task_time_s"]
        st = t["second_task_time_s"]
        print(f"seed {seed:3d} {world.name}: {'ok ' if ok else 'FAIL'} first {ft if ft is None else round(ft, 1)} s, "
              f"second {st if st is None else round(st, 1)} s, {run.entry['counts']['cycles']} cycles, {time.perf_counter() - t0:.0f} s wall", flush=True)
        write_json_atomic(OUT, doc)
    done = [r["both_tasks"] for r in runs.values()]
    summary = {"worlds": len(done), "both_tasks": sum(done), "rate": sum(done) / len(done) if done else None}
    doc[f"{key}-summary"] = summary
    write_json_atomic(OUT, doc)
    print(f"{key}: {summary['both_tasks']}/{summary['worlds']} generated worlds with both tasks done "
          f"({100 * (summary['rate'] or 0):.0f}%; target >= 90%); wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
