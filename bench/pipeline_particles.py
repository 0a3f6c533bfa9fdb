"""The paper's scalability claim, measured: at a fixed per-cycle budget, how many particles AP and EP afford.

    .venv/bin/python -m bench.pipeline_particles [--world indoor-controlled] [--particles 5,10,20,40]
        [--cycles 20] [--budget SECONDS] [--reuse]

For each particle count, AP and EP run the first ``--cycles`` cycles of the ball task side by side
(measured clock). Per cycle the detectors cost what the mode runs (independent of the particles); the
rest (mapping, hypotheses, behavior inference, policy) grows with the particles. A least-squares line
cost = a + b * particles per mode gives the particles a budget affords: (budget - a) / b.
On husky-2019 the detectors are modeled and the per-particle cost is the paper's behavior inference
per world (0.020 s AP, 0.035 s EP: a lower bound, mapping per particle is not reported) against AP's
0.700 s loop. Writes bench/results/pipeline_particles.json.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from toolkit.atomic import write_json_atomic
from toolkit.config import RunConfig
from toolkit.replay.closed_loop import protocol, run_closed_loop
from toolkit.replay.compute import load_profile
from toolkit.sim.world import load_world

RESULTS = Path(__file__).resolve().parent / "results"
PAPER_PER_WORLD_S = {"ap": 0.020, "ep": 0.035}  # Table 1, controlled experiment
PER_PARTICLE_STAGES = ("map", "hypotheses", "behavior", "policy")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="indoor-controlled")
    ap.add_argument("--particles", default="5,10,20,40")
    ap.add_argument("--cycles", type=int, default=20)
    ap.add_argument("--budget", type=float, default=None,
                    help="seconds per cycle on this machine (default: AP's own cycle at 10 particles, measured in the run)")
    ap.add_argument("--reuse", action="store_true", help="fit the rows of the last run again (no new runs)")
    args = ap.parse_args(argv)
    world = load_world(args.world)
    counts = [int(x) for x in args.particles.split(",")]
    rows = json.loads((RESULTS / "pipeline_particles.json").read_text())["rows"] if args.reuse else []
    for n in ([] if args.reuse else counts):
        for mode in ("ap", "ep"):
            t0 = time.perf_counter()
            cfg = RunConfig(mode=mode, particles=n, seed=0, max_cycles=args.cycles)
            run = run_closed_loop(world, cfg, tasks=protocol(world)[:1])
            st = run.entry["stages"]
            cycles = max(1, run.metrics.frames)
            per = {k: st[k]["total_s"] / cycles for k in st if k not in ("language", "annotate", "reanalysis")}
            grow = sum(per.get(k, 0.0) for k in PER_PARTICLE_STAGES)
            rows.append({"mode": mode, "particles": n, "cycles": run.metrics.frames, "detect_s": per.get("detect", 0.0),
                         "per_particle_stages_s": grow, "other_s": sum(per.values()) - grow - per.get("detect", 0.0),
                         "cycle_s": sum(per.values()), "wall_s": time.perf_counter() - t0})
            r = rows[-1]
            print(f"{mode.upper()} {n:3d} particles: cycle {r['cycle_s'] * 1e3:.1f} ms (detect {r['detect_s'] * 1e3:.1f}, "
                  f"map+behavior+policy {grow * 1e3:.1f}) over {r['cycles']} cycles", flush=True)
    if args.budget is None:  # relative to AP at the paper's 10 particles: robust to this machine's load
        ap10 = [r["cycle_s"] for r in rows if r["mode"] == "ap" and r["particles"] == 10]
        args.budget = ap10[0] if ap10 else 0.25
    fits, afford = {}, {}
    for mode in ("ap", "ep"):
        pts = [(r["particles"], r["cycle_s"]) for r in rows if r["mode"] == mode]
        b, a = np.polyfit([p for p, _ in pts], [c for _, c in pts], 1)
        fits[mode] = {"a_s": float(a), "b_s_per_particle": float(b)}
        afford[mode] = int(max(0.0, (args.budget - a) / b)) if b > 0 else None
    husky = load_profile("husky-2019")
    det = {"ap": husky.cycle_s(["ball", "box"]) - husky.per_cycle_s,
           "ep": husky.cycle_s(["general"] + [f"d{i}" for i in range(20)]) - husky.per_cycle_s}
    paper_budget = husky.cycle_s(["ball", "box"])  # AP's 0.700 s loop
    husky_afford = {m: int(max(0.0, (paper_budget - det[m]) / PAPER_PER_WORLD_S[m])) for m in ("ap", "ep")}
    print(f"this machine, budget {args.budget * 1e3:.0f} ms per cycle: AP affords {afford['ap']} particles, "
          f"EP {afford['ep']} (fits: " + ", ".join(f"{m.upper()} {f['a_s'] * 1e3:.1f} ms + {f['b_s_per_particle'] * 1e3:.2f} ms/particle"
                                                    for m, f in fits.items()) + ")")
    print(f"husky-2019, AP's {paper_budget:.3f} s loop as the budget: AP affords {husky_afford['ap']} particles, "
          f"EP {husky_afford['ep']} (its detectors alone take {det['ep']:.2f} s)")
    write_json_atomic(RESULTS / "pipeline_particles.json", {
        "command": "python -m bench.pipeline_particles " + " ".join(argv if argv is not None else __import__("sys").argv[1:]),
        "world": world.name, "rows": rows, "fits": fits, "budget_s": args.budget, "afford": afford,
        "husky_2019": {"budget_s": paper_budget, "detectors_s": det, "per_particle_s": PAPER_PER_WORLD_S,
                       "afford": husky_afford}, "note": "measured under load from other agents on a shared 2-core machine"})
    print(f"wrote {RESULTS / 'pipeline_particles.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
