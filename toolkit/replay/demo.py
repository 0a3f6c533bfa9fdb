"""``aptk demo``: the README's main command, end to end in a few minutes.

1. the log: ``logs/sample-indoor.bag`` when present, else the simulator records the bundled indoor world
   (its default route and instructions) into ``OUT/indoor-controlled.bag`` (kept for the next run);
2. ingest it into ``OUT/dataset``;
3. replay the dataset open loop in AP mode (how fast the pipeline goes over a recorded log);
4. run AP and EP closed loop in the simulator on the log's world, the paper's two commands, on the
   ``husky-2019`` compute profile (the clock charges what the paper's robot computer took per cycle,
   docs/results.md), then again on the measured clock (this machine's wall time);
5. print Table 1 for both clocks side by side with the paper's columns, write ``OUT/results.json``
   (+ Parquet; the husky-2019 runs), ``OUT/results-measured.json`` and ``OUT/demo.rrd`` (the husky-2019
   runs side by side; open it with ``rerun OUT/demo.rrd``).

Run again into the same folder, it replaces its own earlier outputs; a file of one of those names
that no aptk command wrote there is refused before any work unless ``--force`` (toolkit/output_folder.py).
"""

from __future__ import annotations

import time
from pathlib import Path

from ..resources import data_path

SAMPLE_LOG = data_path("logs", "sample-indoor.bag")  # in a source checkout; an installed wheel records one
WORLD = "indoor-controlled"
PAPER_PROFILE = "husky-2019"


def _dataset_cls():
    from ..dataset import Dataset

    return Dataset


OUTPUTS = ("dataset", "demo.rrd", "results.json", "results.parquet", "results-measured.json", "results-measured.parquet",
           "replay.json", "replay.parquet")


def demo(out: Path, *, particles: int | None = None, seed: int = 0, quiet: bool = False, force: bool = False) -> int:
    from ..config import RunConfig
    from ..ingest.core import IngestOptions, ingest
    from ..output_folder import OutputFolder
    from ..sim.world import load_world
    from ..viz.rerun_log import RerunRecording
    from .closed_loop import run_closed_loop
    from .compare import ap_ep_table
    from .compute import clock_label
    from .open_loop import replay
    from .report import print_tasks
    from .results import write_results

    folder = OutputFolder(out, OUTPUTS, command="aptk demo", force=force)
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
            folder.wrote(log.name)
            print(f"[1/5] recorded {log} with the simulator in {time.perf_counter() - t0:.1f} s: {summary}")
    t0 = time.perf_counter()
    ds_path = out / "dataset"
    s = ingest([log], ds_path, IngestOptions(force=True, quiet=quiet))  # the folder check above allowed it
    folder.wrote(ds_path.name)
    print(f"[2/5] ingested in {time.perf_counter() - t0:.1f} s: " + "; ".join(s.lines()))
    ds = _dataset_cls().open(ds_path)
    world = ds.world() or world

    cfg = RunConfig(particles=particles or 10, seed=seed)
    rr = RerunRecording(out / "demo.rrd", roots=("ap", "ep"), force=True)
    try:
        rep = replay(ds, cfg.replace(mode="ap"), quiet=quiet, dataset_path=str(ds_path))
        c = rep.entry["counts"]
        print(f"[3/5] replayed {len(ds)} frames ({c['log_s']:.1f} s of log) in AP mode: {c['frames_processed']} perception cycles "
              f"at {c['perception_hz']:g} Hz in {c['wall_s']:.1f} s = {c['speedup']:.1f}x faster than the log")
        runs: dict[str, list] = {PAPER_PROFILE: [], "measured": []}
        for compute in (PAPER_PROFILE, "measured"):
            for mode in ("ap", "ep"):
                t0 = time.perf_counter()
                logger = rr.run(mode) if compute == PAPER_PROFILE else None
                if logger is not None:
                    logger.log_truth(world.objects)
                run = run_closed_loop(world, cfg.replace(mode=mode, compute=compute), logger=logger, quiet=quiet)
                runs[compute].append(run.entry)
                done = sum(1 for t in run.metrics.tasks if t.success)
                print(f"[4/5] {mode.upper()} closed loop, {compute} clock: {done}/{len(run.metrics.tasks)} tasks, "
                      f"{run.metrics.frames} cycles, {time.perf_counter() - t0:.1f} s wall")
    finally:
        rr.close()
    folder.wrote("demo.rrd")
    j, pq = write_results(out / "results.json", runs[PAPER_PROFILE])
    jm, _ = write_results(out / "results-measured.json", runs["measured"])
    write_results(out / "replay.json", [rep.entry])
    folder.wrote("results.json", "results.parquet", "results-measured.json", "results-measured.parquet",
                 "replay.json", "replay.parquet")
    print(f"[5/5] {world.name}: Table 1, the paper's protocol on the {PAPER_PROFILE} compute profile "
          "(the paper's robot computer: EP 4.141 s, AP 0.700 s per loop; paper's columns for reference)")
    print("      " + clock_label(runs[PAPER_PROFILE][0]["clock"]))
    print(ap_ep_table(runs[PAPER_PROFILE], paper="controlled"))
    for e in runs[PAPER_PROFILE]:
        print_tasks(e)
    print(f"      the same protocol on the measured clock ({clock_label(None)[7:]}):")
    print(ap_ep_table(runs["measured"]))
    for e in runs["measured"]:
        print_tasks(e)
    print(f"wrote {j}, {pq}, {jm} and {out / 'demo.rrd'} (open it with: rerun {out / 'demo.rrd'}) "
          f"in {time.perf_counter() - t_all:.0f} s")
    return 0
