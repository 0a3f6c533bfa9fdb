"""What keeps the robot safe whatever the pipeline decides: the command gate.

``CommandGate`` runs in its own thread and publishes ``/cmd_vel`` every ``period_s`` of robot time,
also while the pipeline is busy stepping (the robot's deadman sees a live pipeline). It sends the
command the executive asked for only while everything is fresh: odometry no older than
``odom_timeout_s`` (0.5 s), a camera image no older than ``camera_timeout_s`` (1 s), the robot clock
advancing, and no e-stop latched; otherwise zero, and the status says why. Every command is clamped
to the velocity limits and ramped within the acceleration limits. The first command sent after a new
decision carries the decision's frame stamp, which gives the frame-to-command latency. A new command
(``set``) goes out at once from the caller's thread, not at the gate thread's next turn: the latency
then holds no thread hand-off (waking a thread that waits for the GIL costs up to the interpreter's
5 ms switch interval).
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

from .codec import Codec
from .frames import Latest
from .topics import TOPIC_CMD_VEL, TWIST


@dataclass(frozen=True)
class Limits:
    v_max: float = 0.6  # m/s (the controller cruises at 0.5)
    w_max: float = 1.2  # rad/s (the controller turns at 1.0)
    a_max: float = 2.0  # m/s^2
    alpha_max: float = 4.0  # rad/s^2
    odom_timeout_s: float = 0.5
    camera_timeout_s: float = 1.0
    period_s: float = 0.05  # robot time between two /cmd_vel


def clamp(v: float, w: float, prev: tuple[float, float], dt: float, lim: Limits) -> tuple[float, float]:
    """(v, w) within the velocity limits and no farther from ``prev`` than the accelerations allow in ``dt``."""
    v = max(-lim.v_max, min(lim.v_max, v))
    w = max(-lim.w_max, min(lim.w_max, w))
    dv, dw = lim.a_max * dt, lim.alpha_max * dt
    v = max(prev[0] - dv, min(prev[0] + dv, v))
    w = max(prev[1] - dw, min(prev[1] + dw, w))
    return v, w


LATENCIES_KEPT = 100_000


@dataclass
class GateStats:
    sent: int = 0
    stale_s: float = 0.0  # robot seconds spent holding the robot because of stale data
    # frame stamp -> its first command (robot time); the newest LATENCIES_KEPT (a long run stays bounded)
    latencies_s: deque = field(default_factory=lambda: deque(maxlen=LATENCIES_KEPT))


class CommandGate:
    def __init__(self, latest: Latest, publish: Callable[[str, bytes | bytearray, object], None], codec: Codec,
                 limits: Limits | None = None) -> None:
        self.latest, self.publish, self.codec = latest, publish, codec
        self.lim = limits or Limits()
        self.stats = GateStats()
        self._want = (0.0, 0.0)
        self._cause: int | None = None
        self._sent = (0.0, 0.0)
        self._lock = threading.Lock()
        self._tick_lock = threading.Lock()  # one tick at a time: the gate thread's or a caller's
        self._last_tick: float | None = None  # monotonic time of the last tick (the ramp's dt)
        self._stop = threading.Event()
        self._kick = threading.Event()  # wakes the gate thread to stop
        self.reason = "waiting"  # why the robot is held: "" when commanding
        self._thread = threading.Thread(target=self._run, name="aptk-cmd-gate", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def set(self, v: float, w: float, cause_stamp_ns: int | None = None) -> float | None:
        """Command (v, w) and send it now (through the same checks and limits as every tick); returns
        the latency of ``cause_stamp_ns`` (robot seconds) when given and the command went out."""
        with self._lock:
            self._want = (float(v), float(w))
            if cause_stamp_ns is not None:
                self._cause = int(cause_stamp_ns)
        if self._stop.is_set():
            return None
        return self.tick()

    def hold_reason(self) -> str:
        """Why commands are zeroed now ("" when fresh): e-stop, no clock, stale odometry or camera."""
        if self.latest.estop:
            return "estop"
        if self.latest.now_ns() is None:
            return "waiting"
        if self.latest.last_wall is None or time.monotonic() - self.latest.last_wall > max(0.5, 2.0 * self.lim.odom_timeout_s / max(self.latest.rate, 1e-3)):
            return "disconnected"
        odom, camera = self.latest.ages_s()
        if odom is None or odom > self.lim.odom_timeout_s:
            return "stale odometry"
        if camera is None or camera > self.lim.camera_timeout_s:
            return "stale camera"
        return ""

    def _run(self) -> None:
        while not self._stop.is_set():
            last = self._last_tick
            period = self.lim.period_s / max(self.latest.rate, 1e-3)
            wait = period if last is None else last + period - time.monotonic()
            if wait > 0 and self._kick.wait(wait):
                break
            if self._last_tick == last:  # no command went out meanwhile (``set`` ticks by itself)
                self.tick()

    def tick(self, dt: float | None = None) -> float | None:
        """Publish the command allowed now; ``dt`` (robot seconds) is the ramp's step, by default the
        time since the last tick. Returns the latency of the decision whose first command this is."""
        with self._tick_lock:
            wall = time.monotonic()
            if dt is None:
                dt = self.lim.period_s if self._last_tick is None else (wall - self._last_tick) * max(self.latest.rate, 1e-3)
            self._last_tick = wall
            reason = self.hold_reason()
            with self._lock:
                want, cause = self._want, self._cause
                self._cause = None
            if reason:
                want = (0.0, 0.0)
                if reason != "waiting":
                    self.stats.stale_s += dt
            self.reason = reason
            v, w = clamp(want[0], want[1], self._sent, dt, self.lim)
            if reason == "estop":
                v, w = 0.0, 0.0  # no ramp-down: stop now
            self._sent = (v, w)
            msg = self.codec.twist(v, w)
            self.publish(TOPIC_CMD_VEL, self.codec.encode(msg, TWIST), msg)
            self.stats.sent += 1
            if cause is not None:
                now = self.latest.now_ns()
                if now is not None and math.isfinite(now):
                    lat = (now - cause) / 1e9
                    self.stats.latencies_s.append(lat)
                    return lat
            return None

    def stop(self) -> None:
        """Zero velocity now and end the thread."""
        self._stop.set()
        self._kick.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        with self._tick_lock:  # a caller's tick in flight ends before the final zeros
            pass
        self._want = (0.0, 0.0)
        self._sent = (0.0, 0.0)
        msg = self.codec.twist(0.0, 0.0)
        for _ in range(3):
            self.publish(TOPIC_CMD_VEL, self.codec.encode(msg, TWIST), msg)
