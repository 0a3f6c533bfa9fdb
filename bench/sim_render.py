"""Simulator throughput: ms per render, and render + record frames per second of wall time.

Runs, side by side in one process on the indoor world at 320x240:
  1. render only, along the default route (ms per render);
  2. the default run recorded as a ROS 1 bag with raw images (as `aptk sim record` does by default);
  3. the same with JPEG (--compressed);
  4. a long run (back and forth across the room, 60 simulated seconds) sampling RSS, to show that
     memory stays flat.
Target: at least 30 simulated camera frames per second of wall time for (2).

    .venv/bin/python -m bench.sim_render [--quick]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import psutil

from toolkit.atomic import write_json_atomic
from toolkit.sim.camera import camera_pose_from_base
from toolkit.sim.record import RouteSpec, record_run
from toolkit.sim.render import Renderer
from toolkit.sim.world import load_world
from toolkit.transforms import Transform

TARGET_FPS = 30.0


def _route_poses(world, n: int) -> list[Transform]:
    pts = [(world.robot_start.x, world.robot_start.y)] + list(world.route)
    seg = np.array(pts)
    d = np.r_[0, np.cumsum(np.linalg.norm(np.diff(seg, axis=0), axis=1))]
    out = []
    for s in np.linspace(0, d[-1], n):
        i = min(np.searchsorted(d, s, side="right") - 1, len(pts) - 2)
        t = (s - d[i]) / max(d[i + 1] - d[i], 1e-9)
        x, y = seg[i] + t * (seg[i + 1] - seg[i])
        yaw = float(np.arctan2(*(seg[i + 1] - seg[i])[::-1]))
        out.append(camera_pose_from_base(Transform.from_xy_yaw(x, y, yaw)))
    return out


class RssSampler(threading.Thread):
    def __init__(self, period_s: float = 0.25) -> None:
        super().__init__(daemon=True)
        self.period = period_s
        self.samples: list[tuple[float, int]] = []
        self._halt = threading.Event()
        self.proc = psutil.Process()

    def run(self) -> None:
        t0 = time.perf_counter()
        while not self._halt.is_set():
            self.samples.append((time.perf_counter() - t0, self.proc.memory_info().rss))
            self._halt.wait(self.period)

    def stop(self) -> None:
        self._halt.set()
        self.join()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (for a smoke check)")
    ap.add_argument("--out", default="bench/results/sim_render.json")
    args = ap.parse_args(argv)
    world = load_world("indoor-controlled")
    n_render = 60 if args.quick else 300
    long_s = 15.0 if args.quick else 60.0

    # 1. render only
    r = Renderer(world, seed=0)
    poses = _route_poses(world, n_render)
    r.render(poses[0])
    times = []
    c0 = time.process_time()
    for p in poses:
        t0 = time.perf_counter()
        r.render(p)
        times.append(time.perf_counter() - t0)
    render_cpu_ms = 1000 * (time.process_time() - c0) / len(poses)
    render_ms = 1000 * float(np.mean(times))

    results: dict = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0], "platform": platform.platform(),
                                 "load_avg_1min": os.getloadavg()[0]},
                     "width": 320, "height": 240, "render_only": {"renders": len(times), "ms_per_render": render_ms,
                                                                   "ms_p90": 1000 * float(np.percentile(times, 90)),
                                                                   "cpu_ms_per_render": render_cpu_ms}}
    with tempfile.TemporaryDirectory() as td:
        for key, compressed in (("record_raw", False), ("record_jpeg", True)):
            c0 = time.process_time()
            s = record_run(world, Path(td) / f"{key}.bag", fmt="ros1", compressed=compressed, quiet=True,
                           duration_s=8.0 if args.quick else None)
            cpu = time.process_time() - c0
            results[key] = {"cpu_ms_per_frame": 1000 * cpu / s.frames, "frames_per_cpu_s": s.frames / cpu, "frames": s.frames, "simulated_s": s.duration_s, "wall_s": s.wall_s,
                            "frames_per_s": s.frames / s.wall_s, "ms_per_frame": 1000 * s.wall_s / s.frames,
                            "realtime_factor": s.duration_s / s.wall_s, "bytes": s.bytes}
        # 4. a long run back and forth across the room, RSS sampled throughout
        legs = tuple([(5.4, 4.0), (2.2, 4.0)] * 20)
        sampler = RssSampler()
        sampler.start()
        s = record_run(world, Path(td) / "long.bag", fmt="ros1", compressed=True, quiet=True, route=RouteSpec(waypoints=legs),
                       instructions=[], duration_s=long_s)
        sampler.stop()
    rss = sampler.samples
    warm = [v for t, v in rss if t >= min(3.0, rss[-1][0] / 4)] or [rss[-1][1]]
    results["long_run"] = {"frames": s.frames, "simulated_s": s.duration_s, "wall_s": s.wall_s, "distance_m": s.distance_m,
                           "rss_start_mb": warm[0] / 2**20, "rss_end_mb": rss[-1][1] / 2**20, "rss_max_mb": max(v for _, v in rss) / 2**20,
                           "frames_per_s": s.frames / s.wall_s}

    raw = results["record_raw"]
    jpg = results["record_jpeg"]
    lr = results["long_run"]
    print(f"indoor-controlled at 320x240 on {os.cpu_count()} CPUs (load avg {results['machine']['load_avg_1min']:.1f})")
    print(f"  render only              {render_ms:6.1f} ms per render   ({1000 / render_ms:5.1f} renders/s; "
          f"{render_cpu_ms:.1f} ms of CPU time per render)")
    print(f"  render + record (raw)    {raw['ms_per_frame']:6.1f} ms per frame    ({raw['frames_per_s']:5.1f} frames/s, "
          f"{raw['frames_per_s'] / TARGET_FPS:.2f}x the 30 frames/s target, {raw['realtime_factor']:.1f}x real time; "
          f"{raw['cpu_ms_per_frame']:.1f} ms of CPU time per frame)")
    print(f"  render + record (JPEG)   {jpg['ms_per_frame']:6.1f} ms per frame    ({jpg['frames_per_s']:5.1f} frames/s, "
          f"{jpg['frames_per_s'] / TARGET_FPS:.2f}x target; {jpg['cpu_ms_per_frame']:.1f} ms of CPU time per frame)")
    print(f"  CPU-bound rate           {1000 / raw['cpu_ms_per_frame']:6.1f} frames per CPU-second (raw), "
          f"{1000 / jpg['cpu_ms_per_frame']:.1f} (JPEG): the frames/s with one core to itself")
    print(f"  recording overhead       {raw['ms_per_frame'] / render_ms:.2f}x render time (raw), {jpg['ms_per_frame'] / render_ms:.2f}x (JPEG)")
    print(f"  long run {lr['simulated_s']:.0f} s / {lr['frames']} frames / {lr['distance_m']:.0f} m: RSS {lr['rss_start_mb']:.0f} MB after warm-up "
          f"-> {lr['rss_end_mb']:.0f} MB at the end (max {lr['rss_max_mb']:.0f} MB; ratio {lr['rss_end_mb'] / lr['rss_start_mb']:.2f})")
    write_json_atomic(args.out, results)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
