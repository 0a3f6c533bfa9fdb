"""Run every benchmark in turn (``make bench``); each prints its ratios and writes bench/results/*.json."""

from __future__ import annotations

import subprocess
import sys
import time

BENCHES = (
    "bench.sim_render",
    "bench.ingest_throughput",
    "bench.nlu_behavior",
    "bench.nlu_h2sl",
    "bench.nlu_freeform",
    "bench.perception_loop",
    "bench.mapping_update",
    "bench.pipeline_replay",
    "bench.pipeline_closed_loop",
    "bench.pipeline_generated",
    "bench.pipeline_particles",
    "bench.pipeline_crossover",  # re-prices bench/results/pipeline_paired.json (bench.pipeline_paired: hours, run apart)
    "bench.annotate_server",
    "bench.sweep_throughput",
    "bench.live_latency",  # a 60 s soak by default; --soak 600 for the 10-minute one
)


def main(argv: list[str]) -> int:
    names = [b for b in BENCHES if not argv or any(a in b for a in argv)]
    failed = []
    for name in names:
        print(f"=== {name}", flush=True)
        t0 = time.perf_counter()
        rc = subprocess.call([sys.executable, "-m", name])
        print(f"=== {name}: exit {rc} after {time.perf_counter() - t0:.0f} s", flush=True)
        if rc:
            failed.append(name)
    if failed:
        print("failed: " + ", ".join(failed), file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
