"""Real processes over real Zenoh on 127.0.0.1: the robot, the pipeline, injectors and observers."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


class Procs:
    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.started: list[subprocess.Popen] = []

    def spawn(self, args: list[str], name: str) -> subprocess.Popen:
        log = (self.tmp / f"{name}.log").open("w")
        p = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT,
                             env={**os.environ, "PYTHONUNBUFFERED": "1"})
        p.log_path = self.tmp / f"{name}.log"  # type: ignore[attr-defined]
        self.started.append(p)
        return p

    def aptk(self, args: list[str], name: str) -> subprocess.Popen:
        return self.spawn([sys.executable, "-m", "toolkit", *args], name)

    def robot(self, port: int, *, rate: float = 2.0, camera_hz: float = 5.0, extra: list[str] = (), name: str = "robot"):
        return self.aptk(["live", "robot", "--listen", f"tcp/127.0.0.1:{port}", "--rate", str(rate),
                          "--camera-hz", str(camera_hz), *extra], name)

    def python(self, code: str, name: str, *args: str) -> subprocess.Popen:
        return self.spawn([sys.executable, "-c", code, *args], name)

    def cleanup(self) -> None:
        for p in self.started:
            if p.poll() is None:
                p.kill()
                p.wait(10)


@pytest.fixture
def procs(tmp_path):
    p = Procs(tmp_path)
    yield p
    p.cleanup()


class Observer:
    """A third Zenoh client in the test process: the status and the commands, as they pass."""

    def __init__(self, port: int) -> None:
        from toolkit.live.codec import Codec
        from toolkit.live.topics import TOPIC_CMD_VEL, TOPIC_STATUS, TWIST
        from toolkit.live.transport import ZenohTransport
        from toolkit.sim.messages_ros import ODOMETRY, STRING
        from toolkit.sim.record import TOPIC_ODOM

        self.codec = Codec()
        self.lock = threading.Lock()
        self.status: list[tuple[float, dict]] = []
        self.cmds: list[tuple[float, float, float]] = []
        self.odom: list[tuple[int, float, float]] = []
        self.t = ZenohTransport(connect=[f"tcp/127.0.0.1:{port}"])

        def on_status(_t, b):
            with self.lock:
                self.status.append((time.monotonic(), json.loads(self.codec.decode(b, STRING).data)))

        def on_cmd(_t, b):
            m = self.codec.decode(b, TWIST)
            with self.lock:
                self.cmds.append((time.monotonic(), m.linear.x, m.angular.z))

        def on_odom(_t, b):
            m = self.codec.decode(b, ODOMETRY)
            st = int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec)
            with self.lock:
                self.odom.append((st, m.twist.twist.linear.x, m.twist.twist.angular.z))

        self.t.subscribe(TOPIC_STATUS, on_status)
        self.t.subscribe(TOPIC_CMD_VEL, on_cmd)
        self.t.subscribe(TOPIC_ODOM, on_odom)

    def wait_for(self, pred, timeout_s: float, what: str):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            with self.lock:
                hit = pred(self)
            if hit:
                return hit
            time.sleep(0.05)
        raise AssertionError(f"timed out after {timeout_s:.0f} s waiting for {what}")

    def close(self) -> None:
        self.t.close()


@pytest.fixture
def observer_factory():
    made = []

    def make(port: int) -> Observer:
        o = Observer(port)
        made.append(o)
        return o

    yield make
    for o in made:
        o.close()
