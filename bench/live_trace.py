"""Where a live decision's latency goes, on both processes' one monotonic clock (same machine).

    .venv/bin/python -m bench.live_trace [--seconds 60] [--mode ap] [--out bench/results/live_trace.json]

Runs ``aptk live robot`` and ``aptk live run`` (as ``bench.live_latency`` does: the robot at nice +5, the
indoor world's second task first, then the soak's tasks) with timing probes wrapped around the robot's
camera event and render and the pipeline's receive, take, step and first command (this module is each
process's entry point: ``python -m bench.live_trace robot|run ARGS``). Per decision, from the camera
event's scheduled time (the frame's stamp on the robot's clock, which at ``--rate 1`` runs on the
monotonic clock from its start): the robot's lateness, render, publish; transport and decode; the wait
for partners and the take; the step (wall, the main thread's CPU, the process's CPU); the executive and
the first command's publish. ``true_latency_s`` is the first command's monotonic time less the stamp's;
``latency_s`` is what the pipeline measured on its estimate of the robot clock, ``clock_error_s`` that
estimate's error when the command went out, ``age_s`` / ``age_clock_s`` the frame's age at take, true and
as the pipeline read it. Prints mean / p50 / p90 / p99 / max of each part and writes them with every
decision's row.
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

ROOT = Path(__file__).resolve().parents[1]
OUT = Path(__file__).resolve().parent / "results" / "live_trace.json"


class _Log:
    def __init__(self, path: str) -> None:
        self.f = open(path, "w", buffering=1, encoding="utf-8")
        self.lock = threading.Lock()

    def __call__(self, **kw) -> None:
        kw["m"] = time.monotonic()
        with self.lock:
            self.f.write(json.dumps(kw) + "\n")


def _probe_robot(log: _Log) -> None:
    from toolkit.live import robot as R

    cam, render, run, on_cmd = R.RobotNode._publish_camera, R.Simulator.render, R.RobotNode.run, R.RobotNode._on_cmd

    def publish_camera(self, t_ns):
        log(ev="cam_start", stamp=t_ns)
        cam(self, t_ns)
        log(ev="cam_end", stamp=t_ns)

    def timed_render(self):
        t0, c0 = time.monotonic(), time.thread_time()
        out = render(self)
        log(ev="render", dt=time.monotonic() - t0, cpu=time.thread_time() - c0)
        return out

    def timed_run(self, stop, duration_s=None):
        log(ev="robot_t0", clock=self.sim.clock_ns, pc=time.perf_counter())  # the loop's wall0: perf_counter is monotonic
        return run(self, stop, duration_s)

    R.RobotNode._publish_camera, R.Simulator.render, R.RobotNode.run = publish_camera, timed_render, timed_run
    del on_cmd


def _probe_pipeline(log: _Log) -> None:
    import toolkit.pipeline.core as C
    from toolkit.live import frames as F, safety as S
    from toolkit.sim.record import TOPIC_RGB

    on_message, take, step, tick = F.Latest.on_message, F.Latest.take, C.Pipeline.step, S.CommandGate.tick

    def probed_on_message(self, topic, data):
        t0 = time.monotonic()
        on_message(self, topic, data)
        if topic == TOPIC_RGB and self.rgb is not None:
            log(ev="rgb_in", stamp=self.rgb[0], t0=t0)

    def probed_take(self, after_ns=-1):
        t0 = time.monotonic()
        f = take(self, after_ns)
        if f is not None:
            log(ev="take", stamp=f.stamp_ns, t0=t0, now=self.now_ns())
        return f

    def probed_step(self, frame, **kw):
        t0, tc, pc = time.monotonic(), time.thread_time(), time.process_time()
        res = step(self, frame, **kw)
        log(ev="step", stamp=frame.stamp_ns, t0=t0, tcpu=time.thread_time() - tc, pcpu=time.process_time() - pc,
            stages={k: v for k, v in res.timings_s.items() if k != "cycle"},
            groups=getattr(self.map, "last_stats", {}).get("isam_updates"))
        return res

    def probed_tick(self, dt=None):
        cause, t0 = self._cause, time.monotonic()
        lat = tick(self, dt)
        if cause is not None:
            log(ev="cmd_out", stamp=cause, t0=t0, lat=lat, now=self.latest.now_ns())
        return lat

    F.Latest.on_message, F.Latest.take, C.Pipeline.step, S.CommandGate.tick = probed_on_message, probed_take, probed_step, probed_tick


def _entry(role: str, args: list[str]) -> int:
    log = _Log(os.environ["APTK_TRACE"])
    (_probe_robot if role == "robot" else _probe_pipeline)(log)
    from toolkit.cli import main

    return int(main(["live", role, *args]) or 0)


def _rows(robot_log: Path, pipe_log: Path) -> list[dict]:
    R = [json.loads(line) for line in robot_log.read_text().splitlines() if line]
    P = [json.loads(line) for line in pipe_log.read_text().splitlines() if line]
    t0 = next(r for r in R if r["ev"] == "robot_t0")

    def sched(stamp: int) -> float:  # the camera event's due time on the monotonic clock
        return t0["pc"] + (stamp - t0["clock"]) / 1e9

    cam: dict[int, dict] = {}
    render = None
    for r in R:
        if r["ev"] == "cam_start":
            cam.setdefault(r["stamp"], {})["start"] = r["m"]
        elif r["ev"] == "render":
            render = r
        elif r["ev"] == "cam_end" and render is not None:
            cam.setdefault(r["stamp"], {}).update(end=r["m"], render_end=render["m"], render=render["dt"], render_cpu=render["cpu"])
    ev: dict[int, dict] = {}
    for p in P:
        e = ev.setdefault(p.get("stamp", -1), {})
        if p["ev"] == "cmd_out":
            e.setdefault("cmd", p)
        else:
            e[p["ev"]] = p
    rows = []
    for st, e in sorted(ev.items()):
        c = cam.get(st)
        if c is None or "end" not in c or not {"cmd", "step", "take", "rgb_in"} <= e.keys():
            continue
        s = sched(st)
        cmd, step, take, rgb = e["cmd"], e["step"], e["take"], e["rgb_in"]
        rows.append({"true_latency_s": cmd["m"] - s, "latency_s": cmd["lat"], "clock_error_s": (cmd["now"] - st) / 1e9 - (cmd["m"] - s),
                     "age_s": take["m"] - s, "age_clock_s": (take["now"] - st) / 1e9,
                     "robot_late_s": c["start"] - s, "render_s": c["render"], "render_cpu_s": c["render_cpu"],
                     "publish_s": c["end"] - c["render_end"], "transport_s": rgb["t0"] - c["end"], "decode_s": rgb["m"] - rgb["t0"],
                     "wait_partners_s": take["t0"] - rgb["m"], "take_s": take["m"] - take["t0"], "to_step_s": step["t0"] - take["m"],
                     "step_s": step["m"] - step["t0"], "step_thread_cpu_s": step["tcpu"], "step_process_cpu_s": step["pcpu"],
                     "executive_s": cmd["t0"] - step["m"], "command_publish_s": cmd["m"] - cmd["t0"], "groups": step.get("groups"),
                     **{f"stage_{k}_s": v for k, v in step["stages"].items()}})
    return rows


def _summary(rows: list[dict]) -> dict:
    out = {}
    for k in rows[0]:
        v = np.array([r.get(k) or 0.0 for r in rows], float)
        out[k] = {"mean": float(v.mean()), "p50": float(np.percentile(v, 50)), "p90": float(np.percentile(v, 90)),
                  "p99": float(np.percentile(v, 99)), "max": float(v.max())}
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] in (["robot"], ["run"]):
        return _entry(argv[0], argv[1:])
    from bench.live_latency import ROBOT_NICE, SOAK_TASKS, TASK2
    from toolkit.atomic import check_output_path, write_json_atomic
    from toolkit.errors import OutputError
    from toolkit.live.transport import free_port

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="wall seconds of the run (default 60)")
    ap.add_argument("--mode", choices=("ap", "ep"), default="ap")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--force", action="store_true", help="replace an existing --out file (the default one always is)")
    args = ap.parse_args(argv)
    try:
        check_output_path(args.out, what="--out", force=args.force or args.out == OUT)
    except OutputError as e:
        print(f"live_trace: error: {e}", file=sys.stderr)
        return 2
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="aptk-bench-trace-") as tmp:
        work = Path(tmp)
        ep = f"tcp/127.0.0.1:{free_port()}"
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        me = [sys.executable, "-m", "bench.live_trace"]
        instr = [a for t in [TASK2, *SOAK_TASKS * 50] for a in ("--instruction", t)]
        with (work / "robot.log").open("w") as rl, (work / "pipe.log").open("w") as pl:
            robot = subprocess.Popen(["nice", "-n", str(ROBOT_NICE), *me, "robot", "--listen", ep], cwd=ROOT, stdout=rl,
                                     stderr=subprocess.STDOUT, env={**env, "APTK_TRACE": str(work / "robot.jsonl")})
            pipe = subprocess.Popen([*me, "run", "--connect", ep, "--connect-timeout", "90", "--mode", args.mode, "--timeout",
                                     str(args.seconds), "--quiet", *instr], cwd=ROOT, stdout=pl, stderr=subprocess.STDOUT,
                                    env={**env, "APTK_TRACE": str(work / "pipe.jsonl")})
            try:
                pipe.wait(args.seconds + 200)
            finally:
                for p in (pipe, robot):
                    if p.poll() is None:
                        p.send_signal(2)
                        try:
                            p.wait(20)
                        except subprocess.TimeoutExpired:
                            p.kill()
        rows = _rows(work / "robot.jsonl", work / "pipe.jsonl")
    if len(rows) < 5:
        print(f"live_trace: only {len(rows)} decisions traced", file=sys.stderr)
        return 1
    summary = _summary(rows)
    print(f"{len(rows)} {args.mode.upper()} decisions, {args.seconds:.0f} s; ms       mean     p50     p90     p99     max")
    for k, s in summary.items():
        scale = 1.0 if k == "groups" else 1e3
        print(f"  {k:24s} " + " ".join(f"{s[q] * scale:7.1f}" for q in ("mean", "p50", "p90", "p99", "max")))
    doc = {"command": "python -m bench.live_trace " + " ".join(argv), "mode": args.mode, "seconds": args.seconds,
           "decisions": len(rows), "load_average_1min_start": round(load0, 2), "load_average_1min_end": round(os.getloadavg()[0], 2),
           "summary": summary, "rows": rows}
    write_json_atomic(args.out, doc)
    print(f"wrote {args.out}; 1-minute load average {doc['load_average_1min_start']} -> {doc['load_average_1min_end']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
