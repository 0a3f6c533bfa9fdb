"""Semantic-map update cost per frame: particles x objects, shared vs per-particle iSAM2, AP vs EP.

    .venv/bin/python -m bench.mapping_update [--frames N] [--quick]

1. Synthetic rooms with 9, 24 and 48 objects; the robot drives a loop; every object inside the
   camera's frustum and range is observed (p = 0.9) with noise. Mean ``SemanticMap.observe`` time per
   frame for 10, 20, 50, 100, 200 particles; and the same frames with copy-on-write layer sharing off
   (one iSAM2 update per particle per frame), side by side.
2. AP vs EP on the same rendered frames of the indoor world (oracle detections, so only mapping is
   timed): AP maps {ball, box}, EP every class.
Writes bench/results/mapping_update.json.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from toolkit.atomic import write_json_atomic
from toolkit.classes import BY_NAME, CLASS_NAMES
from toolkit.mapping import MapConfig, SemanticMap
from toolkit.mapping.visibility import View
from toolkit.messages import Annotation, CameraIntrinsics, Frame, Observation3D
from toolkit.transforms import Transform

K = CameraIntrinsics(320, 240, 307.5, 307.5, 160.0, 120.0)
ANNS = [Annotation("exists", "box"), Annotation("exists", "ball"), Annotation("relation", "ball", "inside", "box")]


def _camera_in_base() -> Transform:
    p = math.radians(30.0)
    z = np.array([math.cos(p), 0.0, -math.sin(p)])
    x = np.array([0.0, -1.0, 0.0])
    m = np.eye(4)
    m[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    m[:3, 3] = (0.5, 0.0, 1.1)
    return Transform.from_matrix(m)


CAM = _camera_in_base()


def synthetic_run(n_objects: int, n_frames: int, seed: int = 0):
    """(frames, observations per frame) for a 12 x 12 m room, robot on a circle looking outwards-ish."""
    rng = np.random.default_rng(seed)
    classes = rng.choice(len(CLASS_NAMES), n_objects)
    pos = np.column_stack([rng.uniform(0.5, 11.5, n_objects), rng.uniform(0.5, 11.5, n_objects), np.zeros(n_objects)])
    for i, c in enumerate(classes):
        pos[i, 2] = BY_NAME[CLASS_NAMES[c]].size[2] / 2
    cfg = MapConfig(bounds=(0, 0, 12, 12))
    depth = np.zeros((K.height, K.width), np.float32)
    out = []
    for t in range(n_frames):
        a = 2 * math.pi * t / n_frames
        base = Transform.from_xy_yaw(6 + 3.5 * math.cos(a), 6 + 3.5 * math.sin(a), a + math.pi / 2 - 0.4)
        f = Frame(t * 10**8, K, base @ CAM, base, np.zeros((K.height, K.width, 3), np.uint8), depth, index=t)
        vis = View(f, cfg).visibility(pos, 0.1)
        obs = []
        for i in np.nonzero((vis > 0) & (rng.random(n_objects) < 0.9))[0]:
            name = CLASS_NAMES[classes[i]]
            s = 0.03
            obs.append(Observation3D(name, 0.9, pos[i] + rng.normal(0, s, 3), np.asarray(BY_NAME[name].size), np.eye(3) * s * s,
                                     f.stamp_ns, 2.0, np.zeros(3)))
        out.append((f, obs))
    return out


def time_map(run, particles: int, mapped, *, share: bool = True, bounds=(0, 0, 12, 12), sensing_range=4.5, seed=0):
    cfg = MapConfig(particles=particles, bounds=bounds, sensing_range=sensing_range, share_layers=share)
    m = SemanticMap(cfg, np.random.default_rng(seed))
    m.annotate(ANNS)
    ts, cpu, updates = [], [], []
    for f, obs in run:
        t0, c0 = time.perf_counter(), time.process_time()
        m.predict(f.base_pose, f.stamp_ns)
        m.observe(f, obs, mapped)
        ts.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        updates.append(m.last_stats.get("isam_updates", 0))
    ts = np.asarray(ts[2:])  # the first frames create every landmark
    # CPU time too: on a shared machine wall time includes waiting for a core
    return {"mean_ms": float(ts.mean() * 1e3), "cpu_ms": float(np.mean(cpu[2:]) * 1e3), "p90_ms": float(np.percentile(ts, 90) * 1e3),
            "isam_updates_per_frame": float(np.mean(updates)), "objects_mapped": m.best().objects.__len__()}


def indoor_frames():
    from toolkit.mapping.oracle import drive_route, oracle_observations, turn_to
    from toolkit.sim.camera import camera_pose_from_base, default_intrinsics
    from toolkit.sim.render import Renderer
    from toolkit.sim.world import load_world

    w = load_world("indoor-controlled")
    k = default_intrinsics()
    r = Renderer(w, k, seed=0)
    poses = drive_route((w.robot_start.x, w.robot_start.y, w.robot_start.yaw), w.route)
    poses += turn_to(poses[-1], w.object("ball_1").position[:2])
    rng = np.random.default_rng(0)
    frames = []
    for i, (x, y, yaw) in enumerate(poses):
        base = Transform.from_xy_yaw(x, y, yaw)
        cam = camera_pose_from_base(base)
        rr = r.render(cam)
        f = Frame(i * 2 * 10**8, k, cam, base, rr.rgb, rr.depth, index=i)
        frames.append((f, rr))
    def run_for(classes):
        return [(f, oracle_observations(w, f, rr, classes, rng)) for f, rr in frames]
    return w, run_for


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--quick", action="store_true", help="fewer sizes (a smoke run)")
    args = ap.parse_args(argv)
    particles = (10, 20) if args.quick else (10, 20, 50, 100, 200)
    objects = (9, 24) if args.quick else (9, 24, 48)
    all_classes = set(CLASS_NAMES)
    res = {"machine": platform.processor() or platform.machine(), "cores": os.cpu_count(), "load_average": os.getloadavg()[0],
           "python": sys.version.split()[0], "frames": args.frames,
           "grid": [], "indoor": {}}
    print(f"load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"{'objects':>7} {'particles':>9} {'shared ms':>10} {'cpu ms':>7} {'upd/frame':>9} {'per-particle ms':>16} {'cpu ms':>7} {'upd/frame':>9} {'speedup':>8}")
    for n_obj in objects:
        run = synthetic_run(n_obj, args.frames)
        for n in particles:
            a = time_map(run, n, all_classes, share=True)
            b = time_map(run, n, all_classes, share=False) if n <= 50 or not args.quick else None
            row = {"objects": n_obj, "particles": n, "shared": a, "per_particle": b}
            res["grid"].append(row)
            bs = f"{b['mean_ms']:16.2f} {b['cpu_ms']:7.2f} {b['isam_updates_per_frame']:9.1f} {b['cpu_ms'] / a['cpu_ms']:7.1f}x" if b else ""
            print(f"{n_obj:7d} {n:9d} {a['mean_ms']:10.2f} {a['cpu_ms']:7.2f} {a['isam_updates_per_frame']:9.1f} {bs}")
    # linearity in particles: cost per particle at 200 vs 10 (24 objects)
    g24 = {r["particles"]: r["shared"]["cpu_ms"] for r in res["grid"] if r["objects"] == 24}
    if 10 in g24 and max(g24) > 10:
        hi = max(g24)
        res["per_particle_ms"] = {str(n): g24[n] / n for n in sorted(g24)}
        print("CPU cost per particle (24 objects): " + ", ".join(f"{n}: {g24[n] / n:.3f} ms" for n in sorted(g24))
              + f"; {hi} vs 10 particles: {g24[hi] / g24[10]:.1f}x the time for {hi // 10}x the particles")
    try:
        w, run_for = indoor_frames()
    except Exception as e:  # the simulator is another area; the synthetic grid still stands
        print(f"indoor AP vs EP skipped: {e}")
    else:
        ap_run, ep_run = run_for({"ball", "box"}), run_for(all_classes)
        for n in (10, 20):
            a = time_map(ap_run, n, {"ball", "box"}, bounds=w.bounds)
            e = time_map(ep_run, n, all_classes, bounds=w.bounds)
            res["indoor"][str(n)] = {"ap": a, "ep": e, "ep_over_ap_cpu": e["cpu_ms"] / a["cpu_ms"]}
            print(f"indoor-controlled, {len(ap_run)} frames, {n} particles: AP {a['mean_ms']:.2f} ms/frame (cpu {a['cpu_ms']:.2f}, "
                  f"{a['objects_mapped']} objects)  EP {e['mean_ms']:.2f} ms/frame (cpu {e['cpu_ms']:.2f}, {e['objects_mapped']} objects)  "
                  f"EP/AP {e['cpu_ms'] / a['cpu_ms']:.1f}x (cpu)")
    out = Path(__file__).resolve().parent / "results" / "mapping_update.json"
    res["command"] = "python -m bench.mapping_update " + " ".join(argv if argv is not None else sys.argv[1:])
    write_json_atomic(out, res)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
