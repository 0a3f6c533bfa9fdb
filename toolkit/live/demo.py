"""``aptk live demo``: the robot process and the pipeline on loopback, the paper's two commands, Table 1.

For each mode a fresh ``aptk live robot`` process is started on a free port of 127.0.0.1; the
pipeline runs in this process as ``aptk live run`` would, is given the world's protocol (the ball
command, then the world's second one) and records the run. Success is scored here, where the world is
known: the object the robot's arm reports having grasped must be the task's true target. A second
run into the same ``--out`` replaces its own files; others of those names need ``--force``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Sequence

from ..config import RunConfig
from ..errors import ConfigError
from ..output_folder import OutputFolder
from ..replay.closed_loop import protocol
from ..replay.compare import ap_ep_table
from ..sim.world import load_world
from .node import LIVE_POSE_WINDOW, PipelineNode
from .transport import ZenohTransport, free_port
from ..resources import package_dir


def start_robot(world: str, port: int, *, rate: float, camera_hz: float, seed: int = 0, extra: Sequence[str] = (),
                log=None) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "toolkit", "live", "robot", "--world", world, "--listen", f"tcp/127.0.0.1:{port}",
           "--rate", str(rate), "--camera-hz", str(camera_hz), "--seed", str(seed), *extra]
    return subprocess.Popen(cmd, stdout=log or subprocess.DEVNULL, stderr=subprocess.STDOUT,
                            cwd=package_dir().parent, env={**os.environ, "PYTHONUNBUFFERED": "1"})


def stop_process(p: subprocess.Popen, timeout_s: float = 10.0) -> int:
    if p.poll() is None:
        p.send_signal(2)
        try:
            return p.wait(timeout_s)
        except subprocess.TimeoutExpired:
            p.kill()
    return p.wait()


def outputs(mode: str) -> tuple[str, str]:
    """What one mode writes into the demo's folder: the robot process's log and the run's recording."""
    return f"robot-{mode}.log", f"live-{mode}.mcap"


def run_mode(world_name: str, mode: str, out: OutputFolder, *, rate: float, camera_hz: float, seed: int, timeout_s: float,
             stop: threading.Event) -> dict:
    world = load_world(world_name)
    tasks = protocol(world)
    port = free_port()
    cfg = RunConfig(mode=mode, seed=seed, particles=20 if world.environment == "outdoor" else 10, pose_window=LIVE_POSE_WINDOW)
    log_name, rec_name = outputs(mode)
    with (out.path / log_name).open("w") as log:  # a process log, appended as it runs (not a result)
        out.wrote(log_name)
        robot = start_robot(world_name, port, rate=rate, camera_hz=camera_hz, seed=seed, log=log)
        t = None
        try:
            t = ZenohTransport(connect=[f"tcp/127.0.0.1:{port}"])
            node = PipelineNode(t, cfg, record=out.path / rec_name, force=True)  # the folder check allowed it
            t0 = time.monotonic()
            node.run([x.text for x in tasks], stop, max_tasks=len(tasks), timeout_s=timeout_s)
            for rec, task, grasped in zip(node.metrics.tasks, tasks, node.grasped + [None] * len(tasks)):
                rec.behavior, rec.target = task.behavior, task.target
                if rec.success:
                    rec.success = task.behavior == "navigate" or grasped == task.target
            out.wrote(rec_name)
            return node.entry(time.monotonic() - t0, world.name)
        finally:
            if t is not None:
                t.close()
            stop_process(robot)


def demo(world: str, out: Path, *, modes: list[str], rate: float = 2.0, camera_hz: float = 15.0, seed: int = 0,
         timeout_s: float = 900.0, force: bool = False) -> int:
    from ..atomic import write_json_atomic
    from .cli import print_result, stop_on_signals

    if not 0 < rate <= 20:
        raise ConfigError(f"--rate {rate}: give a factor in (0, 20]")
    load_world(world)  # a bad name fails here, before any process starts
    folder = OutputFolder(out, [n for m in modes for n in outputs(m)] + ["results.json"], command="aptk live demo",
                          force=force)
    entries = []
    t0 = time.monotonic()
    with stop_on_signals() as stop:
        for m in modes:
            print(f"[{m.upper()}] robot process on loopback at {rate:g}x real time; pipeline: the paper's two commands", flush=True)
            e = run_mode(world, m, folder, rate=rate, camera_hz=camera_hz, seed=seed, timeout_s=timeout_s, stop=stop)
            print_result(e)
            entries.append(e)
            if stop.is_set():
                break
    print(f"{world}: Table 1 of the live runs (robot clock)")
    print(ap_ep_table(entries))
    write_json_atomic(out / "results.json", {"runs": entries})
    folder.wrote("results.json")
    names = ", ".join(f"live-{e['mode']}.mcap" for e in entries)
    print(f"wrote {out}/results.json and the recordings {names} in {time.monotonic() - t0:.0f} s")
    return 130 if stop.is_set() else 0
