"""Live runs: frame-to-command latency (AP and EP), transport cost per RGB-D frame, and a soak.

    .venv/bin/python -m bench.live_latency [--rate 1] [--camera-hz 15] [--soak 60] [--soak-only]

1. Transport: a 320x240 RGB-D frame (rgb8 Image + 16UC1 depth + camera_info + TF) serialized with
   the codec, sent from a Zenoh router session to a client session over TCP on 127.0.0.1, received,
   deserialized and assembled into a ``Frame`` (``live.frames.Latest``), timed per frame; against it
   the AP ``Pipeline.step`` on the same frames (target: transport <= 10 % of the AP step).
2. Latency: the indoor world's second task live (robot process + ``aptk live run`` process) in AP,
   then in EP, at ``--rate`` (1: real time, so the robot clock is the wall clock); the latency of a
   decision is the robot clock when its first ``/cmd_vel`` went out minus the frame's stamp (target:
   p99 within the AP perception loop period + 30 ms).
3. Soak (``--soak SECONDS``; 600 for the issue's 10 minutes): one live run with instructions cycling;
   the pipeline process's RSS and the frames it had not taken are sampled every 5 s; the slope of the
   RSS over the second half of the run is the growth (target: flat).
Writes bench/results/live_latency.json. All numbers are measured on a loaded shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from toolkit.atomic import write_json_atomic

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).resolve().parent / "results" / "live_latency.json"
TASK2 = "pick up the crackers box inside the box"
SOAK_TASKS = ("go to the chair", "go to the box", "pick up the crackers box inside the box", "go to the table")


def transport_cost(n: int = 60) -> dict:
    from toolkit.config import RunConfig
    from toolkit.live.codec import Codec
    from toolkit.live.frames import Latest
    from toolkit.live.node import make_pipeline
    from toolkit.live.transport import ZenohTransport, free_port
    from toolkit.messages import Frame
    from toolkit.sim import camera as cam
    from toolkit.sim.messages_ros import CAMERA_INFO, IMAGE, ODOMETRY, TF
    from toolkit.sim.record import TOPIC_DEPTH, TOPIC_INFO, TOPIC_ODOM, TOPIC_RGB, TOPIC_TF, TOPIC_TF_STATIC
    from toolkit.sim.simulator import Simulator
    from toolkit.sim.world import load_world
    from toolkit.live.topics import CLOCK, TOPIC_CLOCK

    world = load_world("indoor-controlled")
    sim = Simulator(world, seed=0)
    renders = []
    for i in range(n):
        sim.advance(0.3, 0.4, 0.3)
        renders.append((sim.clock_ns, sim.render(), sim.odom_pose, sim.map_to_odom))
    port = free_port()
    robot = ZenohTransport(listen=[f"tcp/127.0.0.1:{port}"], router=True)
    client = ZenohTransport(connect=[f"tcp/127.0.0.1:{port}"])
    codec = Codec()
    M = codec.msgs
    got = threading.Event()
    recv_ns: list[int] = []
    latest = Latest(Codec())

    def on(topic, data):
        latest.on_message(topic, data)
        if topic == TOPIC_RGB:
            recv_ns.append(time.perf_counter_ns())
            got.set()

    for tp in (TOPIC_CLOCK, TOPIC_TF, TOPIC_TF_STATIC, TOPIC_INFO, TOPIC_DEPTH, TOPIC_RGB, TOPIC_ODOM):
        client.subscribe(tp, on)
    time.sleep(1.0)
    rows = []
    lost = 0
    frames: list[Frame] = []
    for t_ns, res, odom, m2o in renders:
        got.clear()
        t0 = time.perf_counter_ns()
        depth_mm = np.clip(np.rint(res.depth * 1000.0), 0, 65535).astype(np.uint16)
        msgs = [(TOPIC_CLOCK, codec.encode(codec.clock(t_ns), CLOCK)),
                (TOPIC_TF_STATIC, codec.encode(M.tf([(t_ns, p, c, tf) for p, c, tf in cam.static_tf_chain()]), TF)),
                (TOPIC_TF, codec.encode(M.tf([(t_ns, "map", "odom", m2o), (t_ns, "odom", "base_link", odom)]), TF)),
                (TOPIC_ODOM, codec.encode(M.odometry(t_ns, odom, 0.0, 0.0), ODOMETRY)),
                (TOPIC_INFO, codec.encode(M.camera_info(t_ns, cam.OPTICAL_FRAME, sim.intrinsics), CAMERA_INFO)),
                (TOPIC_DEPTH, codec.encode(M.image(t_ns, cam.OPTICAL_FRAME, depth_mm, "16UC1", TOPIC_DEPTH), IMAGE)),
                (TOPIC_RGB, codec.encode(M.image(t_ns, cam.OPTICAL_FRAME, res.rgb, "rgb8", TOPIC_RGB), IMAGE))]
        t1 = time.perf_counter_ns()
        for topic, data in msgs:
            robot.publish(topic, data)
        if not got.wait(2.0):
            lost += 1  # images go with congestion control DROP: under load one may not arrive
            continue
        frame = None
        while frame is None and time.perf_counter_ns() - t0 < 5e9:
            frame = latest.take()
            if frame is None:
                time.sleep(0.0005)
        t3 = time.perf_counter_ns()
        if frame is None:
            lost += 1
            continue
        frames.append(frame)
        rows.append({"serialize_s": (t1 - t0) / 1e9, "total_s": (t3 - t0) / 1e9, "send_receive_s": (recv_ns[-1] - t1) / 1e9})
    client.close()
    robot.close()
    pipe = make_pipeline(RunConfig(mode="ap"), world.bounds, world.sensing_range)
    pipe.instruct(TASK2, frames[0].stamp_ns)
    steps = []
    for f in frames:
        t0 = time.perf_counter()
        pipe.step(f)
        steps.append(time.perf_counter() - t0)
    pipe.close()
    tot = float(np.median([r["total_s"] for r in rows]))
    step = float(np.median(steps))
    return {"frames": n, "lost": lost, "bytes_per_frame": int(sum(len(d) for _t, d in msgs)),
            "serialize_p50_s": float(np.median([r["serialize_s"] for r in rows])),
            "send_receive_p50_s": float(np.median([r["send_receive_s"] for r in rows])),
            "transport_p50_s": tot, "transport_p99_s": float(np.percentile([r["total_s"] for r in rows], 99)),
            "ap_step_p50_s": step, "transport_over_ap_step": tot / step}


def _spawn(args, log):
    return subprocess.Popen([sys.executable, "-m", "toolkit", *args], cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})


def live_run(mode: str, rate: float, camera_hz: float, work: Path, instructions, *, timeout_s: float,
             max_tasks: int | None, sample=None) -> dict:
    from toolkit.live.transport import free_port

    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    js = work / f"live-{mode}.json"
    with (work / f"robot-{mode}.log").open("w") as rl, (work / f"pipe-{mode}.log").open("w") as pl:
        robot = _spawn(["live", "robot", "--listen", ep, "--rate", str(rate), "--camera-hz", str(camera_hz)], rl)
        args = ["live", "run", "--connect", ep, "--mode", mode, "--json", str(js), "--force", "--timeout", str(timeout_s), "--quiet"]
        for text in instructions:
            args += ["--instruction", text]
        if max_tasks is not None:
            args += ["--max-tasks", str(max_tasks)]
        pipe = _spawn(args, pl)
        try:
            samples = sample(pipe) if sample is not None else None
            pipe.wait(timeout_s + 120)
        finally:
            for p in (pipe, robot):
                if p.poll() is None:
                    p.send_signal(2)
                    try:
                        p.wait(20)
                    except subprocess.TimeoutExpired:
                        p.kill()
    e = json.loads(js.read_text())
    if samples is not None:
        e["samples"] = samples
    return e


def soak_sampler(seconds: float):
    import psutil

    def sample(proc):
        out = []
        p = psutil.Process(proc.pid)
        t0 = time.monotonic()
        time.sleep(5.0)  # the interpreter and its imports first
        while proc.poll() is None and time.monotonic() - t0 < seconds + 60:
            try:
                rss = p.memory_info().rss
            except psutil.Error:
                break
            if rss == 0:  # the process has exited and not been reaped yet
                break
            out.append({"t_s": round(time.monotonic() - t0, 1), "rss_mb": round(rss / 1e6, 1)})
            time.sleep(5.0)
        return out

    return sample


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1.0)
    ap.add_argument("--camera-hz", type=float, default=15.0)
    ap.add_argument("--soak", type=float, default=60.0, help="soak seconds (600: the issue's 10 minutes; 0: none)")
    ap.add_argument("--soak-only", action="store_true")
    args = ap.parse_args(argv)
    doc: dict = {"command": "python -m bench.live_latency " + " ".join(argv if argv is not None else sys.argv[1:]),
                 "rate": args.rate, "camera_hz": args.camera_hz, "note": "measured on a shared, loaded 2-core machine"}
    with tempfile.TemporaryDirectory(prefix="aptk-bench-live-") as tmp:
        work = Path(tmp)
        if not args.soak_only:
            tc = transport_cost()
            doc["transport"] = tc
            print(f"transport per 320x240 RGB-D frame ({tc['bytes_per_frame'] / 1e6:.2f} MB): p50 {tc['transport_p50_s'] * 1e3:.1f} ms "
                  f"(serialize {tc['serialize_p50_s'] * 1e3:.1f}, send+receive {tc['send_receive_p50_s'] * 1e3:.1f}), "
                  f"AP step p50 {tc['ap_step_p50_s'] * 1e3:.1f} ms: transport/AP step = {tc['transport_over_ap_step']:.2f} "
                  f"(target <= 0.10)", flush=True)
            runs = {}
            for mode in ("ap", "ep"):
                e = live_run(mode, args.rate, args.camera_hz, work, [TASK2], timeout_s=300, max_tasks=1)
                c = e["counts"]
                runs[mode] = {"latency_p50_s": c["latency_p50_s"], "latency_p99_s": c["latency_p99_s"], "cycles": c["cycles"],
                              "perception_loop_period_s": e["table1"].get("perception_loop_period_s"),
                              "dropped_frames": c["dropped_frames"], "task_success": e["tasks"][0]["success"] if e["tasks"] else None,
                              "task_time_s": e["tasks"][0]["time_s"] if e["tasks"] else None, "held_s": c["held_s"],
                              "frame_age_at_take_p50_s": c["frame_age_at_take_p50_s"], "executive_p50_s": c["executive_p50_s"]}
                r = runs[mode]
                print(f"{mode.upper()}: frame->/cmd_vel latency p50 {r['latency_p50_s'] * 1e3:.0f} ms, p99 {r['latency_p99_s'] * 1e3:.0f} ms "
                      f"over {r['cycles']} cycles; perception loop period {r['perception_loop_period_s'] * 1e3:.0f} ms; "
                      f"(the frame's age when taken p50 {r['frame_age_at_take_p50_s'] * 1e3:.0f} ms, executive p50 "
                      f"{r['executive_p50_s'] * 1e3:.0f} ms); task {'ok' if r['task_success'] else 'FAILED'} in "
                      f"{r['task_time_s']:.1f} s", flush=True)
            doc["latency"] = runs
            target = runs["ap"]["perception_loop_period_s"] + 0.030
            doc["latency_target_s"] = target
            print(f"EP/AP p50 latency {runs['ep']['latency_p50_s'] / runs['ap']['latency_p50_s']:.2f}; AP p99 "
                  f"{runs['ap']['latency_p99_s'] * 1e3:.0f} ms vs target {target * 1e3:.0f} ms "
                  f"({'met' if runs['ap']['latency_p99_s'] <= target else 'NOT met'})", flush=True)
        if args.soak > 0:
            tasks = list(SOAK_TASKS) * 200
            e = live_run("ap", args.rate, args.camera_hz, work, tasks, timeout_s=args.soak, max_tasks=None,
                         sample=soak_sampler(args.soak))
            s = e["samples"]
            half = [x for x in s[:-1] if x["t_s"] >= args.soak / 2]  # the last sample may fall in the shutdown
            slope = float(np.polyfit([x["t_s"] for x in half], [x["rss_mb"] for x in half], 1)[0]) * 60 if len(half) >= 3 else None
            c = e["counts"]
            doc["soak"] = {"seconds": args.soak, "cycles": c["cycles"], "tasks_ended": sum(1 for t in e["tasks"] if t["time_s"] is not None),
                           "dropped_frames": c["dropped_frames"], "rss_mb": s, "rss_slope_second_half_mb_per_min": slope,
                           "bad_messages": c["bad_messages"]}
            print(f"soak {args.soak:.0f} s: {c['cycles']} cycles, {doc['soak']['tasks_ended']} tasks ended, RSS "
                  f"{s[0]['rss_mb'] if s else '?'} -> {s[-1]['rss_mb'] if s else '?'} MB, second-half slope "
                  f"{slope if slope is None else round(slope, 2)} MB/min", flush=True)
    write_json_atomic(OUT, doc)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
