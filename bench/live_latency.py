"""Live runs: frame-to-command latency (AP and EP), transport cost per RGB-D frame, and a soak.

    .venv/bin/python -m bench.live_latency [--rate 1] [--camera-hz 15] [--latency-seconds 90]
                                           [--soak 60] [--soak-keyframes 24] [--soak-pose-window 48] [--soak-only]

1. Transport: a 320x240 RGB-D frame with what the robot sends beside it (rgb8 Image + 16UC1 depth +
   camera_info + TF, clock, odometry and a lidar scan; /tf_static once, latched, as the robot sends it)
   serialized with the codec, sent from a Zenoh router session to a client session over TCP on
   127.0.0.1, received, deserialized (``live.frames.Latest.on_message``, in Zenoh's thread) and
   assembled into a ``Frame`` (``Latest.take``: sync, TF lookups, pixels), timed per frame in parts;
   the process's CPU time per frame (both ends); against it the AP ``Pipeline.step`` on the same
   frames, wall and CPU (target: transport <= 10 % of the AP step). With the scan the step does the
   live one's work (scan matching, the lidar's occupancy); the step on the same frames without their
   scans, as this bench measured it before session 15, is reported beside it.
2. Latency: robot process + ``aptk live run`` process, AP then EP, ``--latency-seconds`` each: the
   indoor world's second task first, then the soak's tasks in turn, so that the percentiles rest on
   tens of cycles, not a handful. At ``--rate`` 1 the robot clock is the wall clock. A decision's
   latency is the robot clock when its first ``/cmd_vel`` went out minus its frame's stamp, split into
   the frame's age when taken, the step and the rest (``counts.cycle_timing`` of the run's JSON).
   Target: AP p99 within the AP perception loop period (the mean step) + 30 ms.
3. Soak (``--soak SECONDS``; 600 for the issue's 10 minutes): one AP run with instructions cycling and
   ``keyframe_capacity`` = ``--soak-keyframes`` (24 by default, so the store reaches its bound early in
   the soak: the default 200 needs about 1,000 cycles, 25 minutes at this cycle rate; the bound works
   the same for any capacity) and ``pose_window`` = ``--soak-pose-window`` (48 by default: the live
   run's 120 is reached only some 300 s in, with the graphs growing until then); the pipeline
   process's RSS every 5 s and every status (keyframes, pose nodes, step, latency) through a third
   Zenoh client; the RSS slope after both bounds were first reached, after the store's alone, and
   over the second half (target: flat), and the step and latency in the first and second half (a
   backlog would show as growing latency).
Writes bench/results/live_latency.json (``--out`` elsewhere). The bench runs about 4 minutes plus the soak.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from toolkit.atomic import check_output_path, write_json_atomic
from toolkit.errors import OutputError

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).resolve().parent / "results" / "live_latency.json"
TASK2 = "pick up the crackers box inside the box"
# The simulated robot (renderer, sensors) runs a little below the pipeline: a real robot's drivers have
# their own computer, and here the two share the cores. It renders the frame the pipeline waits for
# while the pipeline idles, so the frames' age is not what this trades.
ROBOT_NICE = 5
SOAK_TASKS = ("go to the chair", "go to the box", "pick up the crackers box inside the box", "go to the table")


def transport_cost(n: int = 60) -> dict:
    from toolkit.config import RunConfig
    from toolkit.live.codec import Codec
    from toolkit.live.frames import Latest
    from toolkit.live.node import make_pipeline
    from toolkit.live.transport import ZenohTransport, free_port
    from toolkit.messages import Frame
    from toolkit.sim import camera as cam
    from toolkit.sim.messages_ros import CAMERA_INFO, IMAGE, ODOMETRY, SCAN, TF
    from toolkit.sim.record import TOPIC_DEPTH, TOPIC_INFO, TOPIC_ODOM, TOPIC_RGB, TOPIC_SCAN, TOPIC_TF, TOPIC_TF_STATIC
    from toolkit.sim.simulator import Simulator
    from toolkit.sim.world import load_world
    from toolkit.live.topics import CLOCK, TOPIC_CLOCK

    world = load_world("indoor-controlled")
    sim = Simulator(world, seed=0)
    renders = []
    for i in range(n + 5):
        sim.advance(0.3, 0.4, 0.3)
        res = sim.render()
        # the simulated camera's millimetres (a RealSense hands them out so): sensor work, not transport
        depth_mm = np.clip(np.rint(res.depth * 1000.0), 0, 65535).astype(np.uint16)
        renders.append((sim.clock_ns, res.rgb, depth_mm, sim.odom_pose, sim.map_to_odom, sim.scan()))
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

    for tp in (TOPIC_CLOCK, TOPIC_TF, TOPIC_TF_STATIC, TOPIC_INFO, TOPIC_DEPTH, TOPIC_RGB, TOPIC_ODOM, TOPIC_SCAN):
        client.subscribe(tp, on)
    time.sleep(1.0)
    # latched, as the robot sends it (once a second), not with every frame
    robot.publish(TOPIC_TF_STATIC, codec.encode(M.tf([(renders[0][0], p, c, tf) for p, c, tf in cam.static_tf_chain()]), TF))
    time.sleep(0.2)
    rows = []
    lost = not_ready = 0
    frames: list[Frame] = []
    cpu0 = time.process_time()
    for i, (t_ns, rgb, depth_mm, odom, m2o, scan) in enumerate(renders):
        got.clear()
        t0 = time.perf_counter_ns()
        msgs = [(TOPIC_CLOCK, codec.encode(codec.clock(t_ns), CLOCK)),
                (TOPIC_TF, codec.encode(M.tf([(t_ns, "map", "odom", m2o), (t_ns, "odom", "base_link", odom)]), TF)),
                (TOPIC_ODOM, codec.encode(M.odometry(t_ns, odom, 0.0, 0.0), ODOMETRY)),
                (TOPIC_SCAN, codec.encode(M.scan(scan, cam.LASER_FRAME, 1 / 40), SCAN)),
                (TOPIC_INFO, codec.encode(M.camera_info(t_ns, cam.OPTICAL_FRAME, sim.intrinsics), CAMERA_INFO)),
                (TOPIC_DEPTH, codec.encode(M.image(t_ns, cam.OPTICAL_FRAME, depth_mm, "16UC1", TOPIC_DEPTH), IMAGE)),
                (TOPIC_RGB, codec.encode(M.image(t_ns, cam.OPTICAL_FRAME, rgb, "rgb8", TOPIC_RGB), IMAGE))]
        t1 = time.perf_counter_ns()
        for topic, data in msgs:
            robot.publish(topic, data)
        if not got.wait(2.0):
            lost += 1  # images go with congestion control DROP: under load one may not arrive
            continue
        t2 = time.perf_counter_ns()
        frame = latest.take()
        while frame is None and time.perf_counter_ns() - t2 < 2e9:  # a partner still on its way
            not_ready += 1
            time.sleep(0.0002)
            frame = latest.take()
        t3 = time.perf_counter_ns()
        if frame is None:
            lost += 1
            continue
        if i < 5:  # warm-up: the first frames pay for code paths run once
            cpu0 = time.process_time()
            continue
        frames.append(frame)
        rows.append({"serialize_s": (t1 - t0) / 1e9, "send_receive_s": (recv_ns[-1] - t1) / 1e9,
                     "assemble_s": (t3 - t2) / 1e9, "total_s": (t3 - t0) / 1e9})
    cpu = (time.process_time() - cpu0) / max(1, len(rows))
    client.close()
    robot.close()

    def ap_steps(frames: list[Frame]) -> tuple[list[float], list[float]]:
        pipe = make_pipeline(RunConfig(mode="ap"), world.bounds, world.sensing_range)
        pipe.instruct(TASK2, frames[0].stamp_ns)
        wall, cpu = [], []
        for f in frames:
            t0, c0 = time.perf_counter(), time.process_time()
            pipe.step(f)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        pipe.close()
        return wall, cpu

    steps, step_cpu = ap_steps(frames)
    # the same frames without their scans: the step the bench measured before it sent the scan
    bare, _ = ap_steps([dataclasses.replace(f, scan=None) for f in frames])
    tot = float(np.median([r["total_s"] for r in rows]))
    step = float(np.median(steps))

    def p50(k):
        return float(np.median([r[k] for r in rows]))

    return {"frames": len(rows), "lost": lost, "partner_not_ready": not_ready, "bytes_per_frame": int(sum(len(d) for _t, d in msgs)),
            "serialize_p50_s": p50("serialize_s"), "send_receive_p50_s": p50("send_receive_s"), "assemble_p50_s": p50("assemble_s"),
            "transport_p50_s": tot, "transport_p99_s": float(np.percentile([r["total_s"] for r in rows], 99)),
            "transport_cpu_s_per_frame": cpu, "ap_step_p50_s": step, "ap_step_p99_s": float(np.percentile(steps, 99)),
            "ap_step_cpu_p50_s": float(np.median(step_cpu)), "transport_over_ap_step": tot / step,
            "ap_step_without_scan_p50_s": float(np.median(bare)), "transport_over_ap_step_without_scan": tot / float(np.median(bare)),
            "transport_cpu_over_ap_step_cpu": cpu / float(np.median(step_cpu))}


def _spawn(args, log, nice: int = 0):
    pre = ["nice", "-n", str(nice)] if nice else []
    return subprocess.Popen([*pre, sys.executable, "-m", "toolkit", *args], cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})


def _reap(p: subprocess.Popen, timeout_s: float) -> float | None:
    """Wait for ``p`` and return the CPU seconds (user + system) it used, or None if it did not end."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if p.returncode is not None:  # reaped already: its CPU time is gone
            return None
        pid, status, ru = os.wait4(p.pid, os.WNOHANG)
        if pid:
            p.returncode = os.waitstatus_to_exitcode(status)
            return ru.ru_utime + ru.ru_stime
        time.sleep(0.1)
    return None


class StatusLog:
    """A Zenoh client beside the run: every /aptk/status (wall time, keyframes, latency) as it passes."""

    def __init__(self, endpoint: str) -> None:
        from toolkit.live.codec import Codec
        from toolkit.live.topics import TOPIC_STATUS
        from toolkit.live.transport import ZenohTransport
        from toolkit.sim.messages_ros import STRING

        self.codec, self.rows, self.t0 = Codec(), [], time.monotonic()
        self.t = ZenohTransport(connect=[endpoint])

        def on(_topic, data):
            d = json.loads(self.codec.decode(data, STRING).data)
            self.rows.append({"t_s": time.monotonic() - self.t0, "keyframes": d.get("keyframes"),
                              "keyframe_bytes": d.get("keyframe_bytes"), "cycles": d.get("cycles"),
                              "latency_s": d.get("latency_s"), "dropped_frames": d.get("dropped_frames"),
                              "pose_nodes": d.get("pose_nodes"), "step_s": (d.get("timings_s") or {}).get("cycle"),
                              "heap_in_use_mb": d.get("heap_in_use_mb"), "heap_free_mb": d.get("heap_free_mb")})

        self.t.subscribe(TOPIC_STATUS, on)

    def close(self) -> None:
        self.t.close()


def live_run(mode: str, rate: float, camera_hz: float, work: Path, instructions, *, timeout_s: float,
             max_tasks: int | None, sample=None, config: Path | None = None, robot_nice: int = ROBOT_NICE) -> dict:
    from toolkit.live.transport import free_port

    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    js = work / f"live-{mode}.json"
    status = None
    with (work / f"robot-{mode}.log").open("w") as rl, (work / f"pipe-{mode}.log").open("w") as pl:
        robot = _spawn(["live", "robot", "--listen", ep, "--rate", str(rate), "--camera-hz", str(camera_hz)], rl, robot_nice)
        args = ["live", "run", "--connect", ep, "--connect-timeout", "90", "--mode", mode, "--json", str(js), "--force",
                "--timeout", str(timeout_s), "--quiet"]
        for text in instructions:
            args += ["--instruction", text]
        if max_tasks is not None:
            args += ["--max-tasks", str(max_tasks)]
        if config is not None:
            args += ["--config", str(config)]
        pipe = _spawn(args, pl)
        cpu = {}
        try:
            if sample is not None:
                status = StatusLog(ep)
            samples = sample(pipe) if sample is not None else None
            cpu["pipeline_s"] = _reap(pipe, timeout_s + 120)
        finally:
            if status is not None:
                status.close()
            if pipe.returncode is None and pipe.poll() is None:
                pipe.send_signal(2)
                cpu["pipeline_s"] = _reap(pipe, 20)
            robot.send_signal(2)
            cpu["robot_s"] = _reap(robot, 20)
            for p in (pipe, robot):
                if p.returncode is None and p.poll() is None:
                    p.kill()
    if not js.is_file():
        raise RuntimeError(f"the {mode} run wrote no result; its output:\n" + (work / f"pipe-{mode}.log").read_text()[-3000:])
    e = json.loads(js.read_text())
    e["cpu_s"] = cpu
    if samples is not None:
        e["samples"] = samples
        e["status_log"] = status.rows if status is not None else []
    return e


def soak_sampler(seconds: float):
    import psutil

    def sample(proc):
        out = []
        p = psutil.Process(proc.pid)
        t0 = time.monotonic()
        time.sleep(5.0)  # the interpreter and its imports first
        while time.monotonic() - t0 < seconds + 60:
            try:  # not proc.poll(): the process is reaped by ``_reap``, which reads its CPU time
                if p.status() == psutil.STATUS_ZOMBIE:
                    break
                rss = p.memory_info().rss
            except psutil.Error:
                break
            if rss == 0:  # the process has exited and not been reaped yet
                break
            out.append({"t_s": round(time.monotonic() - t0, 1), "rss_mb": round(rss / 1e6, 1)})
            time.sleep(5.0)
        return out

    return sample


def slope_mb_per_min(samples: list[dict], t_from: float) -> float | None:
    pts = [x for x in samples[:-1] if x["t_s"] >= t_from]  # the last sample may fall in the shutdown
    if len(pts) < 3:
        return None
    return float(np.polyfit([x["t_s"] for x in pts], [x["rss_mb"] for x in pts], 1)[0]) * 60


def _median(v) -> float | None:
    x = [a for a in v if a is not None]
    return float(np.median(x)) if x else None


def _ms(v) -> str:
    return "-" if v is None else f"{v * 1e3:.0f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1.0)
    ap.add_argument("--camera-hz", type=float, default=15.0)
    ap.add_argument("--latency-seconds", type=float, default=90.0,
                    help="wall seconds of each of the AP and EP latency runs (the second task, then more tasks)")
    ap.add_argument("--soak", type=float, default=60.0, help="soak seconds (600: the issue's 10 minutes; 0: none)")
    ap.add_argument("--soak-keyframes", type=int, default=24,
                    help="the soak's keyframe_capacity, small enough that the store fills early in the soak (default 24)")
    ap.add_argument("--soak-pose-window", type=int, default=48,
                    help="the soak's pose_window, small enough that the pose graphs fill it early in the soak (default 48)")
    ap.add_argument("--soak-only", action="store_true")
    ap.add_argument("--robot-nice", type=int, default=ROBOT_NICE, help=f"niceness of the robot process beside the pipeline (default {ROBOT_NICE})")
    ap.add_argument("--out", type=Path, default=OUT,
                    help="where the JSON goes (default bench/results/live_latency.json; a run on a loaded machine belongs elsewhere)")
    ap.add_argument("--force", action="store_true", help="replace an existing --out file (the default results file is always replaced)")
    args = ap.parse_args(argv)
    try:  # before minutes of measuring: a path that cannot be written, or a user's file, is refused now
        check_output_path(args.out, what="--out", force=args.force or args.out == OUT)
    except OutputError as e:
        print(f"live_latency: error: {e}", file=sys.stderr)
        return 2
    doc: dict = {"command": "python -m bench.live_latency " + " ".join(argv if argv is not None else sys.argv[1:]),
                 "rate": args.rate, "camera_hz": args.camera_hz, "robot_nice": args.robot_nice,
                 "load_average_1min_start": round(os.getloadavg()[0], 2),
                 "note": "measured on a shared 2-core machine"}
    t_start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="aptk-bench-live-") as tmp:
        work = Path(tmp)
        if not args.soak_only:
            tc = transport_cost()
            doc["transport"] = tc
            print(f"transport per 320x240 RGB-D frame ({tc['bytes_per_frame'] / 1e6:.2f} MB): p50 {tc['transport_p50_s'] * 1e3:.2f} ms "
                  f"(serialize {tc['serialize_p50_s'] * 1e3:.2f}, send+receive+decode {tc['send_receive_p50_s'] * 1e3:.2f}, "
                  f"frame assembly {tc['assemble_p50_s'] * 1e3:.2f}), AP step p50 {tc['ap_step_p50_s'] * 1e3:.1f} ms: "
                  f"transport/AP step = {tc['transport_over_ap_step']:.3f} (target <= 0.10); CPU {tc['transport_cpu_s_per_frame'] * 1e3:.2f} ms "
                  f"per frame (both ends) vs {tc['ap_step_cpu_p50_s'] * 1e3:.1f} ms per AP step = {tc['transport_cpu_over_ap_step_cpu']:.3f}; "
                  f"the step on the same frames without their scans {tc['ap_step_without_scan_p50_s'] * 1e3:.1f} ms "
                  f"({tc['transport_over_ap_step_without_scan']:.3f})", flush=True)
            runs = {}
            for mode in ("ap", "ep"):
                e = live_run(mode, args.rate, args.camera_hz, work, [TASK2] + list(SOAK_TASKS) * 50, timeout_s=args.latency_seconds,
                             max_tasks=None, robot_nice=args.robot_nice)
                c, ct = e["counts"], e["counts"]["cycle_timing"]
                t2 = e["tasks"][0] if e["tasks"] else {}
                runs[mode] = {"latency_p50_s": c["latency_p50_s"], "latency_p99_s": c["latency_p99_s"], "cycles": c["cycles"],
                              "perception_loop_period_s": e["table1"].get("perception_loop_period_s"),
                              "dropped_frames": c["dropped_frames"], "task2_success": t2.get("success"), "task2_time_s": t2.get("time_s"),
                              "tasks_ended": sum(1 for t in e["tasks"] if t.get("time_s") is not None), "held_s": c["held_s"],
                              "cycle_timing": ct, "cpu_s": e["cpu_s"], "wall_s": c["wall_s"]}
            doc["latency"] = runs
            target = runs["ap"]["perception_loop_period_s"] + 0.030
            doc["latency_target_s"] = target
            print(f"frame stamp -> first /cmd_vel (robot clock), {args.latency_seconds:.0f} s per mode:")
            print("        cycles  latency p50/p99  frame age p50/p99  step p50/p99  latency-step p50/p99  period  CPU s/wall s")
            for mode, r in runs.items():
                ct = r["cycle_timing"]
                cpu = r["cpu_s"].get("pipeline_s")
                load = "-" if cpu is None else f"{cpu / r['wall_s']:.2f}"
                print(f"  {mode.upper()}  {r['cycles']:6d}  {_ms(r['latency_p50_s']):>7}/{_ms(r['latency_p99_s']):<7}  "
                      f"{_ms(ct['age_s_p50']):>8}/{_ms(ct['age_s_p99']):<8}  {_ms(ct['step_s_p50']):>6}/{_ms(ct['step_s_p99']):<6}  "
                      f"{_ms(ct['latency_less_step_s_p50']):>10}/{_ms(ct['latency_less_step_s_p99']):<10}  "
                      f"{_ms(r['perception_loop_period_s']):>5} ms  {load}", flush=True)
            for mode, r in runs.items():
                how = {True: "ok", False: "FAILED", None: "not finished in the run"}[r["task2_success"]]
                took = "" if r["task2_time_s"] is None else f" in {r['task2_time_s']:.1f} s"
                print(f"  {mode.upper()} second task: {how}{took}; {r['tasks_ended']} tasks ended", flush=True)
            for mode, r in runs.items():
                ct = r["cycle_timing"]
                tail = ct.get("tail")
                line = f"  {mode.upper()} step CPU (the process's) p50/p99 {_ms(ct.get('step_cpu_s_p50'))}/{_ms(ct.get('step_cpu_s_p99'))} ms"
                if tail:
                    sl, al = tail["slowest"], tail["all"]
                    stages = sorted((k[6:-2] for k in sl if k.startswith("stage_")), key=lambda k: -sl[f"stage_{k}_s"])[:4]
                    line += (f"; slowest {tail['cycles']} by latency, mean (all cycles): latency {_ms(sl['latency_s'])} ({_ms(al['latency_s'])}), "
                             f"age {_ms(sl['age_s'])} ({_ms(al['age_s'])}), step wall {_ms(sl['step_s'])} ({_ms(al['step_s'])}), "
                             f"step CPU {_ms(sl['step_cpu_s'])} ({_ms(al['step_cpu_s'])}); " +
                             ", ".join(f"{k} {_ms(sl[f'stage_{k}_s'])} ({_ms(al[f'stage_{k}_s'])})" for k in stages))
                print(line, flush=True)
            ap99 = runs["ap"]["latency_p99_s"]
            print(f"EP/AP p50 latency {runs['ep']['latency_p50_s'] / runs['ap']['latency_p50_s']:.2f}; AP p99 {_ms(ap99)} ms vs target "
                  f"{_ms(target)} ms (AP period + 30 ms): {'met' if ap99 <= target else 'NOT met'}; the live path's own part "
                  f"(latency less the step) AP p99 {_ms(runs['ap']['cycle_timing']['latency_less_step_s_p99'])} ms", flush=True)
        if args.soak > 0:
            doc["soak"] = soak(args, work)
    doc["bench_wall_s"] = round(time.monotonic() - t_start, 1)
    doc["load_average_1min_end"] = round(os.getloadavg()[0], 2)
    write_json_atomic(args.out, doc)
    print(f"wrote {args.out} ({doc['bench_wall_s']:.0f} s; 1-minute load average at the end {doc['load_average_1min_end']})")
    return 0


def heap_slope(log: list[dict], after_s: float) -> float | None:
    """MB per minute of the allocator's bytes in use over the statuses from ``after_s`` on."""
    pts = [(r["t_s"], r["heap_in_use_mb"]) for r in log if r["t_s"] >= after_s and r.get("heap_in_use_mb") is not None]
    if len(pts) < 3:
        return None
    return float(np.polyfit([t for t, _ in pts], [m for _, m in pts], 1)[0]) * 60


def soak(args, work: Path) -> dict:
    cfg = work / "soak.toml"
    cfg.write_text(f"keyframe_capacity = {int(args.soak_keyframes)}\npose_window = {int(args.soak_pose_window)}\n", encoding="utf-8")
    tasks = list(SOAK_TASKS) * 200
    e = live_run("ap", args.rate, args.camera_hz, work, tasks, timeout_s=args.soak, max_tasks=None,
                 sample=soak_sampler(args.soak), config=cfg, robot_nice=args.robot_nice)
    s, log = e["samples"], e["status_log"]
    cap = int(args.soak_keyframes)
    full = next((r["t_s"] for r in log if r["keyframes"] is not None and r["keyframes"] >= cap), None)
    win = int(args.soak_pose_window)
    # the pose graphs at their bound: the first status with a graph at the window (marginalizing from then on)
    nodes = [(r["t_s"], r["pose_nodes"]) for r in log if r["pose_nodes"] is not None]
    window_full = next((t for t, n in nodes if n >= win), None) if win else None
    bound = None if full is None or (win and window_full is None) else max(full, window_full or 0.0)
    c, ct = e["counts"], e["counts"]["cycle_timing"]
    lat = [(r["t_s"], r["latency_s"]) for r in log if r["latency_s"] is not None]
    half = args.soak / 2
    first = [v for t, v in lat if t < half]
    second = [v for t, v in lat if t >= half]
    out = {"seconds": args.soak, "keyframe_capacity": cap, "cycles": c["cycles"],
           "tasks_ended": sum(1 for t in e["tasks"] if t["time_s"] is not None), "dropped_frames": c["dropped_frames"],
           "keyframes_at_end": c["keyframes"], "store_full_at_s": full,
           "pose_window": win, "pose_window_full_at_s": window_full, "pose_nodes_max": max((n for _t, n in nodes), default=None),
           "both_bounds_at_s": bound, "rss_slope_after_both_bounds_mb_per_min": slope_mb_per_min(s, bound) if bound is not None else None,
           "rss_mb": s, "rss_slope_after_full_mb_per_min": slope_mb_per_min(s, full) if full is not None else None,
           "rss_slope_second_half_mb_per_min": slope_mb_per_min(s, half),
           "latency_p50_first_half_s": float(np.median(first)) if first else None,
           "latency_p50_second_half_s": float(np.median(second)) if second else None,
           "step_p50_first_half_s": _median([r["step_s"] for r in log if r["t_s"] < half]),
           "step_p50_second_half_s": _median([r["step_s"] for r in log if r["t_s"] >= half]),
           "latency_p99_s": c["latency_p99_s"], "cycle_timing": ct, "cpu_s": e["cpu_s"], "bad_messages": c["bad_messages"],
           "keyframe_bytes_max": max((r["keyframe_bytes"] or 0 for r in log), default=None),
           # the C allocator's bytes in use (memory.heap_stats, from the status): what a leak would show, apart
           # from the free pool RSS also holds between the node's hand-backs
           "heap_in_use_slope_after_both_bounds_mb_per_min": heap_slope(log, bound) if bound is not None else None,
           "heap_in_use_mb": [{"t_s": round(r["t_s"], 1), "mb": r["heap_in_use_mb"], "free_mb": r["heap_free_mb"]}
                              for r in log[:: max(1, len(log) // 120)] if r.get("heap_in_use_mb") is not None],
           "keyframes_over_time": [{"t_s": round(r["t_s"], 1), "keyframes": r["keyframes"], "bytes": r["keyframe_bytes"]}
                                   for r in log[:: max(1, len(log) // 120)]]}
    sl, sl2 = out["rss_slope_after_full_mb_per_min"], out["rss_slope_second_half_mb_per_min"]
    rss_full = next((x["rss_mb"] for x in s if full is not None and x["t_s"] >= full), None)
    steady = [x for x in s[:-1] if x["t_s"] <= args.soak] or s  # the last sample may fall in the shutdown
    sl3 = out["rss_slope_after_both_bounds_mb_per_min"]
    hs = out["heap_in_use_slope_after_both_bounds_mb_per_min"]
    print(f"soak {args.soak:.0f} s (AP, keyframe_capacity {cap}, pose_window {win}): {c['cycles']} cycles, {out['tasks_ended']} tasks ended; "
          f"keyframe store full at {'-' if full is None else f'{full:.0f}'} s ({c['keyframes']} at the end, at most "
          f"{(out['keyframe_bytes_max'] or 0) / 1e6:.1f} MB of images), pose graphs at their window at "
          f"{'-' if window_full is None else f'{window_full:.0f}'} s (at most {out['pose_nodes_max']} nodes); "
          f"RSS slope after both {'-' if sl3 is None else f'{sl3:+.2f}'} MB/min (heap in use "
          f"{'-' if hs is None else f'{hs:+.2f}'} MB/min); RSS "
          f"{s[0]['rss_mb'] if s else '?'} MB at 5 s, {'-' if rss_full is None else rss_full} MB when full, "
          f"{steady[-1]['rss_mb'] if steady else '?'} MB at {steady[-1]['t_s'] if steady else '?'} s; "
          f"slope after full {'-' if sl is None else f'{sl:+.2f}'} MB/min "
          f"(second half {'-' if sl2 is None else f'{sl2:+.2f}'}); latency p50 {_ms(out['latency_p50_first_half_s'])} ms "
          f"in the first half, {_ms(out['latency_p50_second_half_s'])} ms in the second (step p50 "
          f"{_ms(out['step_p50_first_half_s'])} / {_ms(out['step_p50_second_half_s'])} ms), p99 {_ms(c['latency_p99_s'])} ms",
          flush=True)
    return out


if __name__ == "__main__":
    sys.exit(main())
