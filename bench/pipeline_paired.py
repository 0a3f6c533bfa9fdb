"""Paired AP vs EP over world families: success rates and median paired first-task ratios with 95% CIs.

    .venv/bin/python -m bench.pipeline_paired [--families indoor outdoor indoor-rooms indoor-clutter outdoor-far]
        [--worlds 0-19] [--seeds 0] [--compute husky-2019] [--no-commitment] [--no-depth-obstacles]
        [--particles N] [--redraw-unexplored [auto|on|off]] [--tag NAME]

The issue's protocol is ``--worlds 0-19 --seeds 0 --compute husky-2019`` over all five families (200
episodes). Each episode (family, world, seed, mode) is merged into
bench/results/pipeline_paired[-TAG].json as it finishes, so the protocol can run in parts; the summary
is recomputed over everything stored for the configuration. An episode's key is its configuration in
its world's environment ("auto" resolved), so a configuration that comes to the same as another in a
family (redraw "auto" is "off" indoors and "on" outdoors) finds its episodes there. Worlds run in order of their seed across the
families (world 0 of every family, then world 1, ...), so a run cut short covers every family alike.
The models are loaded once (``LoadedModels``: a snapshot, so a retraining mid-run cannot mix versions)
and their hash is stored with each episode. Targets (issue 14): both tasks >= 90% for
AP and EP in every family; median paired AP/EP first-task time <= 0.6 indoors, <= 0.5 outdoors, the
interval's upper end below 1.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Callable

from toolkit.atomic import write_json_atomic
from toolkit.config import REDRAW_UNEXPLORED, SCAN_MATCHING, RunConfig
from toolkit.replay.closed_loop import LoadedModels, run_closed_loop
from toolkit.replay.paired import pair_summary
from toolkit.sim.generate import ENVIRONMENT, TEMPLATES, generate_world
from bench.pipeline_generated import seeds_of

RESULTS = Path(__file__).resolve().parent / "results"
TARGET = {"indoor": 0.6, "outdoor": 0.5}


def config_key(args, environment: str | None = None) -> str:
    """The run's configuration as a key. With ``environment``: the key of its episodes there, the redraw
    resolved ("auto": on outdoors), so that runs whose settings come to the same in a world share its
    episodes (runs before the option have no redraw in their keys, runs with it on ``|redraw=1``)."""
    key = f"{args.compute}|commit={int(not args.no_commitment)}|depth={int(not args.no_depth_obstacles)}|p={args.particles or 'paper'}"
    key += f"|scan={args.scan_matching}"
    redraw = args.redraw_unexplored
    if environment is None:
        return key + ("" if redraw == "off" else f"|redraw={redraw}")
    if redraw == "auto":
        redraw = RunConfig(redraw_unexplored="auto").for_environment(environment).redraw_unexplored
    return key + ("|redraw=1" if redraw == "on" else "")


def summarize(episodes: dict, key_of: Callable[[str], str]) -> dict:
    """Per family, the paired summary of the episodes stored under ``key_of(family)``."""
    fams: dict[str, dict] = {}
    for ep in episodes.values():
        if ep["config_key"] != key_of(ep["family"]):
            continue
        fam = fams.setdefault(ep["family"], {})
        fam.setdefault((ep["world_seed"], ep["seed"]), {})[ep["mode"]] = ep["table1"]
    out = {}
    for fam, pairs in sorted(fams.items()):
        s = pair_summary(pairs.values())
        env = ENVIRONMENT[fam]
        r = s["first_task_ap_over_ep"]
        s["target_ratio"] = TARGET[env]
        s["ratio_target_met"] = bool(r["median"] is not None and r["median"] <= TARGET[env] and r["hi"] < 1.0)
        s["success_target_met"] = bool((s["ap_both_tasks_rate"] or 0) >= 0.9 and (s["ep_both_tasks_rate"] or 0) >= 0.9)
        out[fam] = s
    return out


def fmt_ci(r: dict) -> str:
    if r["median"] is None:
        return "-"
    return f"{r['median']:.2f} [{r['lo']:.2f}, {r['hi']:.2f}] (n={r['n']})"


def markdown(doc: dict, key_of: Callable[[str], str]) -> str:
    """The docs' tables: per family (with the models each family's episodes ran on), then per episode."""
    eps = sorted((e for e in doc["episodes"].values() if e["config_key"] == key_of(e["family"])),
                 key=lambda e: (e["family"], e["world_seed"], e["seed"], e["mode"]))
    lines = ["| family | pairs | AP both tasks | EP both tasks | first task AP/EP, median [95% CI] (n) | second task AP/EP | models |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for fam, s in summarize(doc["episodes"], key_of).items():
        models = sorted({e["models"] for e in eps if e["family"] == fam})
        lines.append(f"| {fam} | {s['pairs']} | {s['ap_both_tasks']}/{s['pairs']} | {s['ep_both_tasks']}/{s['pairs']} | "
                     f"{fmt_ci(s['first_task_ap_over_ep'])} | {fmt_ci(s['second_task_ap_over_ep'])} | {', '.join(models)} |")
    lines += ["", "| family | world | mode | first s | second s | ok | cycles | bumps | switches | wall s | CPU s | models |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for e in eps:
        t, c = e["table1"], e["counts"]
        ok = t["first_task_success"] and t["second_task_success"]
        times = [f"{v:.0f}" if v is not None and ok_ else "-" for v, ok_ in
                 ((t["first_task_time_s"], t["first_task_success"]), (t["second_task_time_s"], t["second_task_success"]))]
        lines.append(f"| {e['family']} | {e['world_seed']} | {e['mode'].upper()} | {times[0]} | {times[1]} | {'yes' if ok else 'no'} | "
                     f"{c['cycles']} | {c['bumps']} | {c['target_switches']} | {e['wall_s']:.0f} | {e['cpu_s']:.0f} | {e['models']} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", nargs="+", default=list(TEMPLATES), choices=TEMPLATES)
    ap.add_argument("--worlds", default="0-19", help="world seeds of each family, e.g. 0-19 or 0,3,5")
    ap.add_argument("--seeds", default="0", help="run seeds (simulator noise and the map's draws)")
    ap.add_argument("--modes", nargs="+", default=["ap", "ep"], choices=("ap", "ep"))
    ap.add_argument("--compute", default="husky-2019", help="'measured' or a compute profile (default husky-2019)")
    ap.add_argument("--no-commitment", action="store_true", help="the plain argmax policy (ablation)")
    ap.add_argument("--no-depth-obstacles", action="store_true", help="no camera obstacle layer (ablation)")
    ap.add_argument("--redraw-unexplored",
                    nargs="?", const="on", default="off", choices=REDRAW_UNEXPLORED,
                    help="resampling's copies draw their hypotheses over unexplored space anew (RunConfig "
                         "redraw_unexplored): off (default), on (given alone: protocol v10), auto (outdoors only)")
    ap.add_argument("--particles", type=int, default=None, help="default: 10 indoors, 20 outdoors (the paper)")
    ap.add_argument("--scan-matching", choices=SCAN_MATCHING, default="auto",
                    help="the lidar corrects the odometry (planning/scanmatch.py); auto (default): on indoors, "
                         "open outdoors")
    ap.add_argument("--tag", default="", help="results file suffix: bench/results/pipeline_paired-TAG.json")
    ap.add_argument("--rerun", action="store_true", help="run episodes already stored again (default: keep them)")
    ap.add_argument("--merge", nargs="+", default=[], metavar="JSON",
                    help="first merge the episodes of these result files (parts run in parallel with --tag)")
    ap.add_argument("--summary", action="store_true", help="run nothing: summarize the episodes stored for this configuration")
    ap.add_argument("--markdown", action="store_true", help="also print the summary and every episode as Markdown tables (docs/results.md)")
    args = ap.parse_args(argv)
    if args.summary:
        args.families = []
    out = RESULTS / (f"pipeline_paired-{args.tag}.json" if args.tag else "pipeline_paired.json")
    doc = json.loads(out.read_text()) if out.is_file() else {"episodes": {}}
    key = config_key(args)  # the run's name; its episodes' keys are per environment

    def key_of(family: str) -> str:
        return config_key(args, ENVIRONMENT[family])

    for part in args.merge:
        other = json.loads(Path(part).read_text())
        doc["episodes"].update(other["episodes"])  # later files win: a re-run replaces an episode
        doc.setdefault("models", []).extend(m for m in other.get("models", []) if m not in doc["models"])
        doc.setdefault("commands", []).extend(other.get("commands", []))
    if not args.summary:
        cmd = "python -m bench.pipeline_paired " + " ".join(argv if argv is not None else __import__("sys").argv[1:])
        doc.setdefault("commands", []).append(cmd)  # the protocol may be run in parts
    models = LoadedModels.load() if args.families else None
    if models is not None:
        doc.setdefault("models", [])
        if models.version not in doc["models"]:
            doc["models"].append(models.version)
        print(f"models {models.version}", flush=True)
    for wseed in seeds_of(args.worlds):
        for fam in args.families:
            world = generate_world(wseed, fam)
            n = args.particles or (20 if world.environment == "outdoor" else 10)
            for seed in seeds_of(args.seeds):
                row = []
                for mode in args.modes:
                    ek = f"{key_of(fam)}|{fam}|{wseed}|{seed}|{mode}"
                    if ek in doc["episodes"] and not args.rerun:  # modeled clock: a re-run gives the same
                        row.append(f"{mode.upper()} stored")
                        continue
                    cfg = RunConfig(mode=mode, particles=n, seed=seed, compute=args.compute,
                                    commitment=not args.no_commitment, depth_obstacles=not args.no_depth_obstacles,
                                    scan_matching=args.scan_matching, redraw_unexplored=args.redraw_unexplored)
                    t0, c0 = time.perf_counter(), time.process_time()
                    assert models is not None
                    run = run_closed_loop(world, cfg, pipeline_factory=models.pipeline_factory())
                    t = run.entry["table1"]
                    doc["episodes"][ek] = {
                        "config_key": key_of(fam), "family": fam, "world": world.name, "world_seed": wseed, "seed": seed,
                        "mode": mode, "table1": t, "counts": run.entry["counts"], "clock": run.entry["clock"]["name"],
                        "ledger": run.ledger(), "wall_s": time.perf_counter() - t0,
                        "cpu_s": time.process_time() - c0, "models": models.version}
                    ft, st = t["first_task_time_s"], t["second_task_time_s"]
                    row.append(f"{mode.upper()} {'ok ' if t['first_task_success'] and t['second_task_success'] else 'FAIL'} "
                               f"{'-' if ft is None else f'{ft:.0f}'}+{'-' if st is None else f'{st:.0f}'} s "
                               f"({run.entry['counts']['cycles']} cyc, {run.entry['counts']['bumps']} bumps, "
                               f"{time.perf_counter() - t0:.0f} s wall, {time.process_time() - c0:.0f} s CPU)")
                    write_json_atomic(out, doc)
                print(f"{fam:15s} world {wseed:2d} seed {seed}: " + "; ".join(row), flush=True)
    doc.setdefault("summaries", {})[key] = summarize(doc["episodes"], key_of)
    write_json_atomic(out, doc)
    print(f"== {key} (clock {args.compute})")
    for fam, s in doc["summaries"][key].items():
        print(f"{fam:15s} pairs {s['pairs']:2d}: both tasks AP {s['ap_both_tasks']}/{s['pairs']}, EP {s['ep_both_tasks']}/{s['pairs']}; "
              f"first-task AP/EP median {fmt_ci(s['first_task_ap_over_ep'])} (target <= {s['target_ratio']}); "
              f"second-task {fmt_ci(s['second_task_ap_over_ep'])}")
    if args.markdown:
        print(markdown(doc, key_of))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
