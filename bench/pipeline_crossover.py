"""Where adaptive perception starts to pay: the paired AP/EP first-task ratio against per-detector latency.

    .venv/bin/python -m bench.pipeline_crossover [--from bench/results/pipeline_paired.json]
        [--latencies 0.002,0.01,0.02,0.05,0.1,0.1385,0.2,0.3,0.5] [--verify 0.02] [--families ...]

Under a modeled clock the robot's behavior does not depend on what a cycle costs, so each recorded
AP/EP pair of the paired benchmark (husky-2019 clock) is re-priced (``toolkit.replay.paired.reprice``)
with every detector's latency set to each point of the sweep (the general model keeps its cost ratio
to the tiny ones, 11.8x, and the fixed per-cycle cost stays 0.423 s). ``--verify L`` re-runs the pairs
of one world (of each ``--verify-families``) at latency L and checks that the re-priced times equal the re-run's.
Writes bench/results/pipeline_crossover.json and docs/img/crossover.png.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from toolkit.atomic import write_json_atomic
from toolkit.config import RunConfig
from toolkit.replay.closed_loop import run_closed_loop
from toolkit.replay.compute import ModeledClock, load_profile
from toolkit.replay.paired import bootstrap_median, ratio, reprice
from toolkit.sim.generate import ENVIRONMENT, generate_world

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"
PNG = ROOT / "docs" / "img" / "crossover.png"
DEFAULT_LATENCIES = "0.002,0.005,0.01,0.02,0.05,0.1,0.1385,0.2,0.3,0.5"


def pairs_of(doc: dict, profile_name: str) -> dict:
    """(family, world, seed) -> {mode: episode} for the episodes run on ``profile_name`` with the defaults."""
    out: dict = {}
    for ep in doc["episodes"].values():
        if not ep["config_key"].startswith(f"{profile_name}|commit=1|depth=1"):
            continue
        out.setdefault((ep["family"], ep["world_seed"], ep["seed"]), {})[ep["mode"]] = ep
    return {k: v for k, v in out.items() if "ap" in v and "ep" in v}


def first_ratio(pair: dict, old, new) -> float | None:
    a, e = pair["ap"]["ledger"]["tasks"][0], pair["ep"]["ledger"]["tasks"][0]
    if not (a["success"] and e["success"]):
        return None
    return ratio(reprice(a, old, new), reprice(e, old, new))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from", dest="src", default=str(RESULTS / "pipeline_paired.json"))
    ap.add_argument("--profile", default="husky-2019")
    ap.add_argument("--latencies", default=DEFAULT_LATENCIES, help="seconds per frame per tiny detector")
    ap.add_argument("--verify", type=float, default=None, help="re-run one world's AP/EP pair at this latency")
    ap.add_argument("--verify-families", nargs="+", default=["indoor"], help="families whose first pair is re-run")
    ap.add_argument("--families", nargs="+", default=None)
    args = ap.parse_args(argv)
    doc = json.loads(Path(args.src).read_text())
    base = load_profile(args.profile)
    pairs = pairs_of(doc, base.name)
    if args.families:
        pairs = {k: v for k, v in pairs.items() if k[0] in args.families}
    lats = [float(x) for x in args.latencies.split(",")]
    report = {"command": "python -m bench.pipeline_crossover " + " ".join(argv if argv is not None else __import__("sys").argv[1:]),
              "source": args.src, "profile": base.to_dict(), "pairs": len(pairs), "sweep": {}, "verify": []}
    by_env: dict[str, list] = {}
    for (fam, w, s), pair in pairs.items():
        by_env.setdefault(f"all {ENVIRONMENT[fam]}", []).append(pair)
        by_env.setdefault(fam, []).append(pair)
    print(f"{len(pairs)} AP/EP pairs re-priced; first-task AP/EP median [95% CI] at each tiny-detector latency")
    for group, ps in sorted(by_env.items()):
        rows = []
        for lat in lats:
            new = base.with_detector_latency(lat)
            ci = bootstrap_median([first_ratio(p, base, new) for p in ps])
            rows.append({"latency_s": lat, "ap_cycle_s": new.cycle_s(["ball", "box"]),
                         "ep_cycle_s": new.cycle_s(["general"] + [f"d{i}" for i in range(20)]), **ci})
        report["sweep"][group] = rows
        cross = next((r["latency_s"] for r in rows if r["median"] is not None and r["median"] < 1.0), None)
        cells = ", ".join(f"{r['latency_s']:g} s -> {r['median']:.2f}" if r["median"] is not None else f"{r['latency_s']:g} s -> -"
                          for r in rows)
        print(f"  {group:15s} ({len(ps)} pairs): {cells}" + (f"; AP faster from {cross:g} s" if cross is not None else ""))
    if args.verify is not None:
        new = base.with_detector_latency(args.verify)
        seen = set()
        for (fam, w, s), pair in sorted(pairs.items()):
            if fam in seen or fam not in args.verify_families:
                continue
            seen.add(fam)
            world = generate_world(w, fam)
            for mode in ("ap", "ep"):
                ep = pair[mode]
                cfg = RunConfig(mode=mode, seed=s, particles=20 if world.environment == "outdoor" else 10, compute=base.name)
                run = run_closed_loop(world, cfg, clock=ModeledClock(new))
                for k, task in enumerate(ep["ledger"]["tasks"]):
                    want = reprice(task, base, new)
                    got = run.metrics.tasks[k].time_s if k < len(run.metrics.tasks) else None
                    same = (want is None and got is None) or (want is not None and got is not None and math.isclose(want, got, rel_tol=1e-9))
                    report["verify"].append({"family": fam, "world": w, "seed": s, "mode": mode, "task": k + 1,
                                             "repriced_s": want, "rerun_s": got, "equal": same})
                    print(f"  verify {fam} world {w} {mode.upper()} task {k + 1}: re-priced {want} s, re-run {got} s: "
                          f"{'equal' if same else 'DIFFERENT'}")
    old = RESULTS / "pipeline_crossover.json"
    if args.verify is None and old.is_file():  # keep the last verification (re-runs are the expensive part)
        report["verify"] = json.loads(old.read_text()).get("verify", [])
    write_json_atomic(RESULTS / "pipeline_crossover.json", report)
    _plot(report, lats)
    print(f"wrote {RESULTS / 'pipeline_crossover.json'} and {PNG}")
    return 0


def _plot(report: dict, lats: list[float]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    for group, rows in sorted(report["sweep"].items()):
        pts = [(r["latency_s"], r["median"], r["lo"], r["hi"]) for r in rows if r["median"] is not None]
        if not pts:
            continue
        x, m, lo, hi = zip(*pts)
        style = "-" if group.startswith("all ") else "--"
        ax.plot(x, m, style, marker="o", ms=3, label=f"{group} (n={rows[0]['n']})")
        if group.startswith("all "):
            ax.fill_between(x, lo, hi, alpha=0.15)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axvline(0.1385, color="grey", lw=0.8, ls=":")
    ax.text(0.1385, ax.get_ylim()[1] * 0.97, " husky-2019", color="grey", va="top", fontsize=8)
    ax.set_xscale("log")
    ax.set_xlabel("per-detector latency (s per frame, tiny model)")
    ax.set_ylabel("first task AP / EP (paired median)")
    ax.set_title("Adaptive perception pays once detectors are slow")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    PNG.parent.mkdir(parents=True, exist_ok=True)
    tmp = PNG.with_suffix(".tmp.png")
    fig.savefig(tmp)
    tmp.replace(PNG)


if __name__ == "__main__":
    raise SystemExit(main())
