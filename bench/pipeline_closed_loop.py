"""Closed-loop AP vs EP in the bundled worlds: Table 1 per world and the ratios the issue targets.

    .venv/bin/python -m bench.pipeline_closed_loop [--worlds indoor-controlled outdoor-exploratory] [--particles N]

Targets: AP completes both tasks in both worlds; AP first-task time <= 0.6 x EP's indoors; behavior
inference per world lower for AP than EP. Writes bench/results/pipeline_closed_loop.json.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from toolkit.atomic import write_json_atomic
from toolkit.config import RunConfig
from toolkit.replay.closed_loop import run_closed_loop
from toolkit.replay.compare import ap_ep_table
from bench.pipeline_oracle import oracle_run_kwargs
from toolkit.sim.world import load_world

RESULTS = Path(__file__).resolve().parent / "results"


def ratio(a, b):
    return a / b if isinstance(a, (int, float)) and isinstance(b, (int, float)) and b else None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", nargs="+", default=["indoor-controlled", "outdoor-exploratory"])
    ap.add_argument("--particles", type=int, default=None, help="default: 10 indoors, 20 outdoors (the paper)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--oracle", action="store_true", help="ground-truth detections (bench/pipeline_oracle.py): the pipeline apart from the detectors")
    args = ap.parse_args(argv)
    report = {"command": "python -m bench.pipeline_closed_loop " + " ".join(argv or []), "worlds": {}}
    for name in args.worlds:
        world = load_world(name)
        n = args.particles or (20 if world.environment == "outdoor" else 10)
        entries = []
        for mode in ("ap", "ep"):
            t0 = time.perf_counter()
            cfg = RunConfig(mode=mode, particles=n, seed=args.seed)
            run = run_closed_loop(world, cfg, **(oracle_run_kwargs(world, cfg) if args.oracle else {}))
            run.entry["wall_s"] = time.perf_counter() - t0
            entries.append(run.entry)
        a, e = (x["table1"] for x in entries)
        r = {
            "ap_both_tasks": bool(a["first_task_success"] and a["second_task_success"]),
            "ep_both_tasks": bool(e["first_task_success"] and e["second_task_success"]),
            "first_task_time_ap_over_ep": ratio(a["first_task_time_s"], e["first_task_time_s"]),
            "second_task_time_ap_over_ep": ratio(a["second_task_time_s"], e["second_task_time_s"]),
            "perception_loop_ep_over_ap": ratio(e["perception_loop_period_s"], a["perception_loop_period_s"]),
            "behavior_per_world_ap_over_ep": ratio(a["behavior_inference_s_per_world"], e["behavior_inference_s_per_world"]),
        }
        report["worlds"][name] = {"particles": n, "runs": entries, "ratios": r}
        print(f"== {name} ({world.environment}), {n} particles")
        print(ap_ep_table(entries, paper="exploratory" if world.environment == "outdoor" else "controlled"))
        for k, v in r.items():
            print(f"  {k}: {v if not isinstance(v, float) else round(v, 3)}")
        for x in entries:
            print(f"  {x['mode'].upper()} wall {x['wall_s']:.1f} s, {x['counts']['cycles']} cycles")
    out = RESULTS / ("pipeline_closed_loop_oracle.json" if args.oracle else "pipeline_closed_loop.json")
    report["oracle_detections"] = bool(args.oracle)
    write_json_atomic(out, report)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
