"""Closed-loop AP vs EP in the bundled worlds: Table 1 per world and the ratios the issue targets.

    .venv/bin/python -m bench.pipeline_closed_loop [--worlds indoor-controlled outdoor-exploratory] [--particles N]
                                                   [--seeds 0-4] [--compute measured|husky-2019]

Targets: AP completes both tasks in both worlds; AP first-task time <= 0.6 x EP's indoors; behavior
inference per world lower for AP than EP. With several seeds (the simulator's noise and the filter's
draws) each seed's AP and EP run side by side, and the summary gives the success counts and the median
of the per-seed ratios. Writes bench/results/pipeline_closed_loop.json.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from toolkit.atomic import write_json_atomic
from toolkit.config import RunConfig
from toolkit.replay.closed_loop import run_closed_loop
from toolkit.replay.compare import ap_ep_table
from bench.pipeline_oracle import oracle_run_kwargs
from toolkit.sim.world import load_world
from bench.pipeline_generated import seeds_of

RESULTS = Path(__file__).resolve().parent / "results"


def ratio(a, b):
    return a / b if isinstance(a, (int, float)) and isinstance(b, (int, float)) and b else None


def summarize(per_seed: dict) -> dict:
    """Success counts and the median of each per-seed ratio (seeds where a ratio exists)."""
    rs = [v["ratios"] for v in per_seed.values()]
    out = {"seeds": len(rs), "ap_both_tasks": sum(r["ap_both_tasks"] for r in rs),
           "ep_both_tasks": sum(r["ep_both_tasks"] for r in rs)}
    for k in ("first_task_time_ap_over_ep", "second_task_time_ap_over_ep", "perception_loop_ep_over_ap",
              "behavior_per_world_ap_over_ep"):
        vals = [r[k] for r in rs if r[k] is not None]
        out[f"median_{k}"] = statistics.median(vals) if vals else None
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", nargs="+", default=["indoor-controlled", "outdoor-exploratory"])
    ap.add_argument("--particles", type=int, default=None, help="default: 10 indoors, 20 outdoors (the paper)")
    ap.add_argument("--seed", type=int, default=None, help="one seed (default 0)")
    ap.add_argument("--seeds", default=None, help="several seeds, e.g. 0-4 (overrides --seed)")
    ap.add_argument("--compute", default="measured", help="the clock: 'measured' (this machine) or a compute profile")
    ap.add_argument("--oracle", action="store_true", help="ground-truth detections (bench/pipeline_oracle.py): the pipeline apart from the detectors")
    args = ap.parse_args(argv)
    seeds = seeds_of(args.seeds) if args.seeds else [args.seed or 0]
    report = {"command": "python -m bench.pipeline_closed_loop " + " ".join(argv or []), "seeds": seeds, "worlds": {}}
    for name in args.worlds:
        world = load_world(name)
        n = args.particles or (20 if world.environment == "outdoor" else 10)
        per_seed = {}
        for seed in seeds:
            entries = []
            for mode in ("ap", "ep"):
                t0 = time.perf_counter()
                cfg = RunConfig(mode=mode, particles=n, seed=seed, compute=args.compute)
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
            per_seed[str(seed)] = {"runs": entries, "ratios": r}
            print(f"== {name} ({world.environment}), {n} particles, seed {seed}")
            print(ap_ep_table(entries, paper="exploratory" if world.environment == "outdoor" else "controlled"))
            for k, v in r.items():
                print(f"  {k}: {v if not isinstance(v, float) else round(v, 3)}")
            for x in entries:
                print(f"  {x['mode'].upper()} wall {x['wall_s']:.1f} s, {x['counts']['cycles']} cycles")
        summary = summarize(per_seed)
        report["worlds"][name] = {"particles": n, "per_seed": per_seed, "summary": summary}
        if len(seeds) > 1:
            print(f"== {name}: {len(seeds)} seeds: " + ", ".join(f"{k} {v if not isinstance(v, float) else round(v, 3)}"
                                                         for k, v in summary.items()))
    stem = "pipeline_closed_loop" + ("_oracle" if args.oracle else "") + ("" if args.compute == "measured" else f"_{args.compute}")
    out = RESULTS / f"{stem}.json"
    report["compute"] = args.compute
    report["oracle_detections"] = bool(args.oracle)
    write_json_atomic(out, report)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
