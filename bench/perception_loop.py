"""Perception loop benchmark: per-detector latency at 320x240 and the EP / AP loop period.

Frames: the robot's camera along the indoor-controlled world's route (every 0.3 m, facing the way
it drives), rendered once. The loop is what the pipeline runs per frame: detect with the selected
detectors, then lift every detection to 3D. EP runs the whole bank; AP runs the cheapest cover of
the classes of "retrieve the ball inside the box" (ball, box). EP and AP are timed interleaved,
frame by frame, in one run, under each thread setting (one thread; onnxruntime intra-op threads
on both cores; a pool of two workers with one thread each), so their ratios share the machine's
load. Run: ``.venv/bin/python -m bench.perception_loop [--repeats N]``; writes
``bench/results/perception_loop.json``.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

AP_INSTRUCTION = "retrieve the ball inside the box"
AP_CLASSES_FALLBACK = ("ball", "box")


def route_frames(world, step_m: float = 0.3):
    from toolkit.messages import Frame
    from toolkit.sim.camera import camera_in_base, default_intrinsics
    from toolkit.sim.render import Renderer
    from toolkit.transforms import Transform

    k = default_intrinsics()
    ren = Renderer(world, k, seed=0)
    pts = [(world.robot_start.x, world.robot_start.y)] + list(world.route)
    frames = []
    for (x0, y0), (x1, y1) in zip(pts[:-1], pts[1:]):
        d = math.hypot(x1 - x0, y1 - y0)
        yaw = math.atan2(y1 - y0, x1 - x0)
        for i in range(max(1, int(d / step_m))):
            t = i * step_m / d
            base = Transform.from_xy_yaw(x0 + t * (x1 - x0), y0 + t * (y1 - y0), yaw)
            cam = base @ camera_in_base()
            res = ren.render(cam)
            frames.append(Frame(len(frames) * 100_000_000, k, cam, base, res.rgb, res.depth, index=len(frames)))
    return frames


def ap_classes() -> tuple[tuple[str, ...], str]:
    """The perception model's detector classes for the AP instruction, or the known answer without it."""
    try:
        from toolkit.nlu.grounder import Grounder

        g = Grounder.load().ground(AP_INSTRUCTION)
        if g.detectors:
            return tuple(g.detectors), "nlu grounder"
    except Exception:  # the language models are another area's; fall back to the instruction's classes
        pass
    return AP_CLASSES_FALLBACK, "fixed (ball, box)"


def loop_once(bank, lifter, frame, names) -> tuple[float, int]:
    t0 = time.perf_counter()
    dets = bank.detect(frame.rgb, names)
    obs = lifter.lift(frame, dets)
    return time.perf_counter() - t0, len(obs)


def main(argv=None) -> int:
    from toolkit.perception.bank import DetectorBank, Runtime
    from toolkit.perception.lift import Lifter
    from toolkit.perception.profile import candidate_runtimes, time_detector
    from toolkit.perception.select import select_detectors
    from toolkit.sim.world import load_world

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2, help="passes over the route frames per setting")
    ap.add_argument("--bank", type=Path)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results" / "perception_loop.json")
    args = ap.parse_args(argv)

    bank = DetectorBank.load(args.bank)
    world = load_world("indoor-controlled")
    frames = route_frames(world)
    lifter = Lifter(max_range=world.sensing_range)
    classes, source = ap_classes()
    sel = select_detectors(bank, classes)
    ep_names, ap_names = list(bank.names), list(sel.detectors)
    print(f"{len(frames)} indoor-controlled route frames at 320x240; EP runs {len(ep_names)} detectors, "
          f"AP ({AP_INSTRUCTION!r}, classes from {source}: {', '.join(classes)}) runs {', '.join(ap_names)}")

    settings = {}
    for rt in candidate_runtimes():
        bank.set_runtime(rt)
        for f in frames[:2]:
            loop_once(bank, lifter, f, ep_names)
        ep_t, ap_t, ep_obs, ap_obs = [], [], 0, 0
        for _ in range(args.repeats):
            for f in frames:
                t, n = loop_once(bank, lifter, f, ep_names)
                ep_t.append(t)
                ep_obs += n
                t, n = loop_once(bank, lifter, f, ap_names)
                ap_t.append(t)
                ap_obs += n
        key = f"intra{rt.intra_op_threads}_workers{rt.workers}"
        settings[key] = {
            "intra_op_threads": rt.intra_op_threads, "workers": rt.workers,
            "ep_period_s": float(np.median(ep_t)), "ap_period_s": float(np.median(ap_t)),
            "ep_mean_s": float(np.mean(ep_t)), "ap_mean_s": float(np.mean(ap_t)),
            "ratio": float(np.median(ep_t) / np.median(ap_t)),
            "ep_observations_per_frame": ep_obs / len(ep_t), "ap_observations_per_frame": ap_obs / len(ap_t),
        }
        s = settings[key]
        print(f"  {key:18s} EP {s['ep_period_s'] * 1000:7.1f} ms  AP {s['ap_period_s'] * 1000:6.1f} ms  "
              f"EP/AP {s['ratio']:5.2f}")
    best_ep = min(settings, key=lambda k: settings[k]["ep_period_s"])
    best_ap = min(settings, key=lambda k: settings[k]["ap_period_s"])

    # Per-detector latency (one detector alone, one intra-op thread) and the 3D step alone.
    bank.set_runtime(Runtime(1, 1))
    imgs = [f.rgb for f in frames[:: max(1, len(frames) // 10)]]
    latency = {d.name: time_detector(d, imgs, repeats=args.repeats) for d in bank.detectors}
    dets_all = [bank.detect(f.rgb, ep_names) for f in frames]
    lift_t = []
    for f, dets in zip(frames, dets_all):
        t0 = time.perf_counter()
        lifter.lift(f, dets)
        lift_t.append((time.perf_counter() - t0) / max(1, len(dets)))
    print("per-detector latency (1 thread, 320x240): " +
          ", ".join(f"{n} {v * 1000:.2f} ms" for n, v in latency.items()))
    print(f"3D step: {np.median(lift_t) * 1000:.2f} ms per detection (median)")
    best = settings[best_ap]
    print(f"AP period {best['ap_period_s'] * 1000:.1f} ms (target <= 60), EP/AP {best['ratio']:.2f} (target >= 5); "
          f"fastest EP setting: {best_ep}, fastest AP setting: {best_ap}")

    out = {
        "benchmark": "perception_loop", "machine": {"cpus": len(os.sched_getaffinity(0)), "platform": platform.platform()},
        "frames": len(frames), "world": "indoor-controlled", "ap_instruction": AP_INSTRUCTION,
        "ap_classes": list(classes), "ap_classes_source": source, "ap_detectors": ap_names,
        "ep_detectors": ep_names, "settings": settings, "fastest_ep_setting": best_ep, "fastest_ap_setting": best_ap,
        "ep_ap_ratio": best["ratio"], "ap_period_s": best["ap_period_s"],
        "ep_period_s": settings[best_ap]["ep_period_s"],
        "detector_latency_s": latency, "lift_per_detection_s": float(np.median(lift_t)),
        "targets": {"ep_ap_ratio_min": 5.0, "ap_period_s_max": 0.060},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    from toolkit.atomic import write_json_atomic

    write_json_atomic(args.out, out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
