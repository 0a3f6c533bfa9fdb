"""``aptk demo``: the README's main command, end to end in a few minutes.

1. the log: ``logs/sample-indoor.bag`` when present, else the simulator records the bundled indoor world
   (its default route and instructions) into ``OUT/indoor-controlled.bag`` (kept for the next run);
2. ingest it into ``OUT/dataset``;
3. replay the dataset open loop in AP mode (how fast the pipeline goes over a recorded log);
4. run AP and EP closed loop in the simulator on the log's world, the paper's two commands;
5. print the two Table 1 columns side by side (with the paper's), write ``OUT/results.json`` (+ Parquet)
   and ``OUT/demo.rrd`` (both runs side by side; open it with ``rerun OUT/demo.rrd``).
"""

from __future__ import annotations

import time
from pathlib import Path

from ..resources import data_path

SAMPLE_LOG = data_path("logs", "sample-indoor.bag")  # in a source checkout; an installed wheel records one
WORLD = "indoor-controlled"


def _dataset_cls():
    from ..dataset import Dataset

    return Dataset


def demo(out: Path, *, particles: int | None = None, seed: int = 0, quiet: bool = False) -> int:
    from ..config import RunConfig
    from ..ingest.core import IngestOptions, ingest
    from ..sim.world import load_world
    from ..viz.rerun_log import RerunRecording
    from .closed_loop import run_closed_loop
    from .compare import ap_ep_table
    from .open_loop import replay
    from .report import print_tasks
    from .results import write_results

    out.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    world = load_world(WORLD)
    if SAMPLE_LOG.is_file():
        log = SAMPLE_LOG
        print(f"[1/5] log: {log} (committed sample)")
    else:
        log = out / f"{WORLD}.bag"
        if log.is_file():
            print(f"[1/5] log: {log} (recorded by an earlier demo)")
        else:
            from ..sim.record import record_run

            t0 = time.perf_counter()
            summary = record_run(world, log, seed=seed)
            print(f"[1/5] recorded {log} with the simulator in {time.perf_counter() - t0:.1f} s: {summary}")
    t0 = time.perf_counter()
    ds_path = out / "dataset"
    s = ingest([log], ds_path, IngestOptions(force=True, quiet=quiet))
    print(f"[2/5] ingested in {time.perf_counter() - t0:.1f} s: " + "; ".join(s.lines()))
    ds = _dataset_cls().open(ds_path)
    world = ds.world() or world

    cfg = RunConfig(particles=particles or 10, seed=seed)
    rr = RerunRecording(out / "demo.rrd", roots=("ap", "ep"))
    try:
        rep = replay(ds, cfg.replace(mode="ap"), quiet=quiet, dataset_path=str(ds_path))
        c = rep.entry["counts"]
        print(f"[3/5] replayed {len(ds)} frames ({c['log_s']:.1f} s of log) in AP mode: {c['frames_processed']} perception cycles "
              f"at {c['perception_hz']:g} Hz in {c['wall_s']:.1f} s = {c['speedup']:.1f}x faster than the log")
        entries = []
        for mode in ("ap", "ep"):
            t0 = time.perf_counter()
            logger = rr.run(mode)
            logger.log_truth(world.objects)
            run = run_closed_loop(world, cfg.replace(mode=mode), logger=logger, quiet=quiet)
            entries.append(run.entry)
            done = sum(1 for t in run.metrics.tasks if t.success)
            print(f"[4/5] {mode.upper()} closed loop: {done}/{len(run.metrics.tasks)} tasks, {run.metrics.frames} cycles, "
                  f"{time.perf_counter() - t0:.1f} s wall")
    finally:
        rr.close()
    j, pq = write_results(out / "results.json", entries)
    write_results(out / "replay.json", [rep.entry])
    print(f"[5/5] {world.name}: Table 1 for this run (paper's columns for reference)")
    print(ap_ep_table(entries, paper="controlled"))
    for e in entries:
        print_tasks(e)
    print(f"wrote {j}, {pq} and {out / 'demo.rrd'} (open it with: rerun {out / 'demo.rrd'}) in {time.perf_counter() - t_all:.0f} s")
    return 0
