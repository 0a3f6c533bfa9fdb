"""Sweep throughput: one local worker vs two, the local pool vs Ray on the same machine, and the cost of
scheduling and bookkeeping per episode, all measured side by side in one run.

    .venv/bin/python -m bench.sweep_throughput [--episodes 8] [--max-cycles 3] [--noop 60] [--rounds 3]

1. Real closed-loop episodes (the bundled worlds, AP, ``--max-cycles`` cycles per task, distinct seeds)
   through ``run_sweep`` on warm executors (each worker has run one episode first, so model loading is
   not counted): ``LocalPool(1)``, ``LocalPool(2)``, and Ray with 2 CPUs (``RayPool("auto", 2)``), all
   three held open and run one after another in each of ``--rounds`` rounds; the ratios are medians of
   the per-round ratios. Targets: two workers >= 1.7x the throughput of one; Ray within 10% of the pool.
   Ray runs its workers at nice 19; run the benchmark under ``nice -n 19`` so that both kinds of worker
   get the same share of a shared machine.
2. Episodes that do nothing (a world file that fails to parse: the episode is an error row at once) on
   a warm pool of one: wall time per episode is the whole per-episode overhead (queueing, pickling, the
   worker's round trip, the log and row files, the progress line); target <= 50 ms. Also the driver's
   own bookkeeping per episode and the spec's key computation per episode on a 10,000-episode grid.
Writes bench/results/sweep_throughput.json. On a machine whose cores other jobs use too, the scaling
ratio measures the share of the cores the sweep got, not only the sweep (the JSON records the load).
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from toolkit.atomic import write_json_atomic
from toolkit.sweep import rows
from toolkit.sweep.executors import LocalPool, RayPool
from toolkit.sweep.runner import run_sweep
from toolkit.sweep.spec import parse_spec_text

OUT = Path(__file__).resolve().parent / "results" / "sweep_throughput.json"


def spec_of(seeds: str, max_cycles: int, where: Path, worlds: str = "[indoor-controlled, outdoor-exploratory]"):
    text = f"closed_loop: {{worlds: {worlds}}}\nmodes: [ap]\nseeds: {seeds}\nconfig: {{max_cycles: {max_cycles}}}\n"
    return parse_spec_text(text, str(where / "spec.yaml"), base=where)


def timed(executor, spec, out: Path) -> dict:
    s = run_sweep(spec, out, executor, quiet=True)
    assert s.failed == 0 or all("WorldSpecError" in (out / "logs" / f"{k}.log").read_text() for k in s.failed_keys), (
        s.failed_keys
    )
    cpu = [c for c in rows.read_rows(out, ["cpu_s"]).column("cpu_s").to_pylist() if c is not None]
    return {
        "episodes": s.ran,
        "wall_s": s.wall_s,
        "episodes_per_s": s.ran / s.wall_s if s.wall_s else None,
        "episode_cpu_s_mean": statistics.mean(cpu) if cpu else None,
        "bookkeeping_ms_mean": 1000 * statistics.mean(s.bookkeeping_s) if s.bookkeeping_s else None,
        "bookkeeping_ms_max": 1000 * max(s.bookkeeping_s) if s.bookkeeping_s else None,
        "bookkeeping_cpu_ms_mean": 1000 * statistics.mean(s.bookkeeping_cpu_s) if s.bookkeeping_cpu_s else None,
    }


def warm(executor, tmp: Path, name: str, n: int, max_cycles: int) -> None:
    """Every worker loads the models once (an episode each), outside the timing."""
    run_sweep(
        spec_of(f"1000-{999 + n}", max_cycles, tmp, "[outdoor-exploratory]"), tmp / f"{name}-warm", executor, quiet=True
    )


def rounds(executors: dict, tmp: Path, n: int, max_cycles: int, n_rounds: int) -> dict:
    """The same ``n`` episodes on each executor in turn, ``n_rounds`` times: the load of the machine
    changes from minute to minute, so each round's ratios compare runs made one right after another."""
    spec = spec_of(f"0-{n // 2 - 1}", max_cycles, tmp)
    per: dict[str, list] = {k: [] for k in executors}
    for r in range(n_rounds):
        for name, ex in executors.items():
            res = timed(ex, spec, tmp / f"{name}-{r}")
            per[name].append(res)
            print(
                f"round {r + 1}: {name:>9}: {res['episodes']} episodes in {res['wall_s']:.1f} s = "
                f"{res['episodes_per_s']:.3f} episodes/s, {res['episode_cpu_s_mean']:.2f} CPU-s per episode",
                flush=True,
            )
    return per


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=8, help="real episodes per executor (even)")
    ap.add_argument("--max-cycles", type=int, default=3)
    ap.add_argument("--noop", type=int, default=60, help="do-nothing episodes for the overhead")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of (1 worker, 2 workers, Ray) runs")
    args = ap.parse_args(argv)
    load0 = os.getloadavg()
    res: dict = {
        "cores": os.cpu_count(),
        "loadavg_before": load0,
        "episodes": args.episodes,
        "max_cycles": args.max_cycles,
    }
    with tempfile.TemporaryDirectory(prefix="aptk-bench-sweep-") as d:
        tmp = Path(d)
        # 2. per-episode overhead on do-nothing episodes (first: it needs only a cheap warm-up)
        broken = tmp / "broken"
        broken.mkdir()
        for i in range(args.noop + 1):
            (broken / f"w{i}.yaml").write_text(f"format: aptk-world/1\nname: broken-{i}\n")
        wl = "[" + ", ".join(f"broken/w{i}.yaml" for i in range(1, args.noop + 1)) + "]"
        one, two, ray = LocalPool(1), LocalPool(2), None
        try:
            run_sweep(spec_of("0", 1, tmp, "[broken/w0.yaml]"), tmp / "noop-warm", one, quiet=True)
            res["noop_local"] = timed(one, spec_of("0", 1, tmp, wl), tmp / "noop")
            res["noop_local"]["overhead_ms_per_episode"] = (
                1000 * res["noop_local"]["wall_s"] / res["noop_local"]["episodes"]
            )
            t0 = time.perf_counter()
            ray = RayPool("auto", 2)
            res["ray_start_s"] = time.perf_counter() - t0
            res["noop_ray"] = timed(ray, spec_of("0", 1, tmp, wl), tmp / "noop-ray")
            res["noop_ray"]["overhead_ms_per_episode"] = 1000 * res["noop_ray"]["wall_s"] / res["noop_ray"]["episodes"]
            executors = {"1 worker": one, "2 workers": two, "Ray 2": ray}
            for name, ex in executors.items():
                warm(ex, tmp, name, ex.workers, args.max_cycles)
            res["rounds"] = rounds(executors, tmp, args.episodes, args.max_cycles, args.rounds)
        finally:
            one.close()
            two.close()
            if ray is not None:
                ray.close()
        # key computation per episode on a 10,000-episode grid (generated families: no world is made)
        t0 = time.perf_counter()
        big = parse_spec_text(
            "closed_loop: {families: {indoor: 0-2499, outdoor: 0-2499}}\nmodes: [ap, ep]\n",
            str(tmp / "big.yaml"),
            base=tmp,
        )
        res["spec_10k"] = {
            "episodes": len(big.episodes),
            "parse_s": time.perf_counter() - t0,
            "ms_per_episode": 1000 * (time.perf_counter() - t0) / len(big.episodes),
        }
    res["loadavg_after"] = os.getloadavg()
    rr = res["rounds"]
    eps = {k: [x["episodes_per_s"] for x in v] for k, v in rr.items()}
    scale = statistics.median(b / a for a, b in zip(eps["1 worker"], eps["2 workers"]))
    ray_over = statistics.median(a / b - 1 for a, b in zip(eps["2 workers"], eps["Ray 2"]))
    over = res["noop_local"]["overhead_ms_per_episode"]
    cpu1 = statistics.median(x["episode_cpu_s_mean"] for x in rr["1 worker"])
    cpu2 = statistics.median(x["episode_cpu_s_mean"] for x in rr["2 workers"])
    res["ratios"] = {
        "two_over_one": scale,
        "ray_overhead_vs_local": ray_over,
        "overhead_ms_per_episode_local": over,
        "overhead_ms_per_episode_ray": res["noop_ray"]["overhead_ms_per_episode"],
        "episode_cpu_two_over_one": cpu2 / cpu1,
        "per_round_episodes_per_s": eps,
    }
    res["targets"] = {
        "two_over_one >= 1.7": scale >= 1.7,
        "ray_overhead <= 0.10": ray_over <= 0.10,
        "overhead_ms_per_episode <= 50": over <= 50,
    }
    write_json_atomic(OUT, res)
    print(
        f"two workers / one: {scale:.2f}x, median of {len(eps['1 worker'])} rounds (target >= 1.7; "
        f"load average {load0[0]:.1f} before, {res['loadavg_after'][0]:.1f} after, "
        f"{os.cpu_count()} cores; CPU-s per episode {cpu1:.2f} with one worker, {cpu2:.2f} with two)"
    )
    print(
        f"Ray (2 CPUs) vs local pool (2 workers): {100 * ray_over:+.1f}% time per episode, median of the rounds "
        "(target <= +10%); "
        f"Ray start-up {res['ray_start_s']:.1f} s, not counted"
    )
    print(
        f"per-episode scheduling + bookkeeping: {over:.1f} ms local, "
        f"{res['noop_ray']['overhead_ms_per_episode']:.1f} ms Ray "
        f"(target <= 50 ms); driver bookkeeping {res['noop_local']['bookkeeping_ms_mean']:.1f} ms wall, "
        f"{res['noop_local']['bookkeeping_cpu_ms_mean']:.1f} ms CPU per episode; "
        f"keys {res['spec_10k']['ms_per_episode']:.3f} ms per episode over {res['spec_10k']['episodes']} episodes"
    )
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
