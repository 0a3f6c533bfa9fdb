"""Open-loop replay speed: the recorded indoor log through the pipeline in AP (and EP) mode.

    .venv/bin/python -m bench.pipeline_replay [--log logs/sample-indoor.bag]

Records the bundled indoor world (default route) when no log is given and none was recorded before,
ingests it, replays it at the default perception rate (3 Hz of log time) and at every frame, and
prints wall time against the log's duration (target: AP at least 5x faster than the log).
Writes bench/results/pipeline_replay.json.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from toolkit.atomic import write_json_atomic
from toolkit.config import RunConfig
from toolkit.replay.open_loop import replay

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).resolve().parent / "results" / "pipeline_replay.json"
WORK = ROOT / "runs" / "bench"


def main(argv=None) -> int:
    from toolkit.ingest.core import IngestOptions, ingest
    from toolkit.replay.demo import _dataset_cls
    from toolkit.sim.world import load_world

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--log", default=None)
    ap.add_argument("--modes", nargs="+", default=["ap", "ep"])
    args = ap.parse_args(argv)
    WORK.mkdir(parents=True, exist_ok=True)
    log = Path(args.log) if args.log else ROOT / "logs" / "sample-indoor.bag"
    if not log.is_file():
        log = WORK / "indoor-controlled.bag"
        if not log.is_file():
            from toolkit.sim.record import record_run

            record_run(load_world("indoor-controlled"), log, seed=0)
    ds_path = WORK / "indoor-dataset"
    ingest([log], ds_path, IngestOptions(force=True, quiet=True))
    ds = _dataset_cls().open(ds_path)
    rows = []
    for mode in args.modes:
        for hz in (3.0, 0.0):
            run = replay(ds, RunConfig(mode=mode), perception_hz=hz, dataset_path=str(ds_path))
            c = run.entry["counts"]
            rows.append({"mode": mode, "perception_hz": hz, "frames": len(ds), "processed": c["frames_processed"],
                         "log_s": c["log_s"], "wall_s": c["wall_s"], "speedup": c["speedup"],
                         "perception_loop_period_s": run.entry["table1"]["perception_loop_period_s"]})
            print(f"{mode.upper()} at {'every frame' if hz == 0 else f'{hz:g} Hz'}: {c['frames_processed']} of {len(ds)} frames, "
                  f"{c['log_s']:.1f} s of log in {c['wall_s']:.1f} s = {c['speedup']:.1f}x faster than the log "
                  f"(loop period {run.entry['table1']['perception_loop_period_s'] * 1e3:.1f} ms)", flush=True)
    by = {(r["mode"], r["perception_hz"]): r for r in rows}
    if ("ap", 3.0) in by and ("ep", 3.0) in by:
        print(f"EP/AP wall-time ratio at 3 Hz: {by[('ep', 3.0)]['wall_s'] / by[('ap', 3.0)]['wall_s']:.2f}")
    write_json_atomic(OUT, {"command": "python -m bench.pipeline_replay", "log": str(log), "rows": rows})
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
