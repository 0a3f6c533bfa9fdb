"""The robot side: the simulator as its own process, in real time (or ``rate`` times faster).

Events run on the simulated clock, each at its nominal period: odometry and ``/clock`` and ``/tf``
(50 Hz), lidar (40 Hz), the camera (RGB, aligned depth, camera_info and a ``/tf`` at the image's own
stamp, 15 Hz), and ``/tf_static`` and ``/sim/world`` once a second (Zenoh has no latched topics
without a cache, so they are repeated). Between events the base moves with the newest ``/cmd_vel``,
unless it is older than the deadman timeout, the e-stop is latched, or the arm is busy: then it stands.
A camera frame that is already late by half a period when its turn comes is skipped (counted), so a
slow renderer never makes the clock slip.

The arm is a request/response (``/arm/execute``, docs/live.md): the robot holds the base, waits the
arm's time (unfold, grasp, lift; the creep to grasp distance) on its own clock and answers which
object it grasped. The grasp succeeds as in the closed loop: an object of the asked class lies
ahead (within 45 degrees) no farther than ``MAX_APPROACH_M``.

``faults``: (sensor, start, seconds) windows, counted from the first moving ``/cmd_vel``, in which odometry
(with its ``/tf``) or the camera publishes nothing, to test the pipeline's stale-sensor stop.

``state_path``: the true pose, odometry and clock are saved there (atomically, twice a second) and
resumed on start, as a real robot whose driver restarts stays where it stands.
"""

from __future__ import annotations

import json
import math
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ..atomic import write_json_atomic
from ..errors import AptkError
from ..replay.closed_loop import APPROACH_SPEED_MPS, ARM_S, GRASP_DISTANCE_M, MAX_APPROACH_M
from ..sim import camera as cam
from ..sim.record import DEFAULT_START_NS, TOPIC_DEPTH, TOPIC_INFO, TOPIC_ODOM, TOPIC_RGB, TOPIC_SCAN, TOPIC_TF, \
    TOPIC_TF_STATIC, TOPIC_WORLD, world_payload
from ..sim.messages_ros import CAMERA_INFO, IMAGE, ODOMETRY, SCAN, STRING, TF
from ..sim.simulator import Simulator
from ..sim.world import WorldSpec
from .codec import Codec, Undecodable
from .topics import BOOL, CLOCK, SERVICE_ARM, TOPIC_CLOCK, TOPIC_CMD_VEL, TOPIC_ESTOP, TWIST
from .transport import Request, Transport


class StateError(AptkError):
    """A --state file the robot cannot resume from."""


@dataclass
class RobotStats:
    camera_frames: int = 0
    camera_skipped: int = 0
    cmd_vel: int = 0
    deadman_stops: int = 0
    bad_messages: dict[str, int] = field(default_factory=dict)
    arm_requests: int = 0


class RobotNode:
    def __init__(self, world: WorldSpec, transport: Transport, *, rate: float = 1.0, seed: int = 0,
                 camera_hz: float = 15.0, odom_hz: float = 50.0, lidar_hz: float = 40.0, deadman_s: float = 0.5,
                 width: int = 320, height: int = 240, state_path: str | Path | None = None,
                 faults: Sequence[tuple[str, float, float]] = (), start_ns: int = DEFAULT_START_NS) -> None:
        self.world, self.t, self.rate = world, transport, float(rate)
        self.codec = Codec()
        self.sim = Simulator(world, seed=seed, width=width, height=height, start_ns=start_ns)
        self.periods_ns = {"odom": int(1e9 / odom_hz), "lidar": int(1e9 / lidar_hz), "camera": int(1e9 / camera_hz),
                           "latched": 1_000_000_000, "state": 500_000_000}
        self.deadman_ns = int(deadman_s * 1e9)
        self.state_path = Path(state_path) if state_path else None
        self.stats = RobotStats()
        # (sensor, start, end) in ns after the first moving /cmd_vel: that sensor publishes nothing meanwhile (tests)
        self.faults = [(k, int(a * 1e9), int((a + d) * 1e9)) for k, a, d in faults]
        self._first_cmd_ns: int | None = None
        self._lock = threading.Lock()
        self._cmd = (0.0, 0.0)
        self._cmd_ns: int | None = None  # robot clock when the newest /cmd_vel arrived
        self._estop = False
        self._arm_until_ns: int | None = None
        self._arm_reply: tuple[Request, dict] | None = None
        if self.state_path is not None and self.state_path.is_file():
            self._resume(self._read_state(self.state_path))
        self.t.subscribe(TOPIC_CMD_VEL, self._on_cmd)
        self.t.subscribe(TOPIC_ESTOP, self._on_estop)
        self._arm_poll = self.t.serve(SERVICE_ARM)
        self._world_json = json.dumps(world_payload(world), separators=(",", ":"))

    # -- inputs (Zenoh threads) ---------------------------------------------------------------------
    def _bad(self, reason: str) -> None:
        with self._lock:
            self.stats.bad_messages[reason] = self.stats.bad_messages.get(reason, 0) + 1

    def _on_cmd(self, _topic: str, data: bytes) -> None:
        try:
            m = self.codec.decode(data, TWIST)
        except Undecodable as e:
            return self._bad(e.reason)
        v, w = float(m.linear.x), float(m.angular.z)
        if not (math.isfinite(v) and math.isfinite(w)):
            return self._bad("non_finite")
        with self._lock:
            self._cmd, self._cmd_ns = (v, w), self.sim.clock_ns
            if self._first_cmd_ns is None and (v or w):
                self._first_cmd_ns = self.sim.clock_ns
            self.stats.cmd_vel += 1

    def _on_estop(self, _topic: str, data: bytes) -> None:
        try:
            m = self.codec.decode(data, BOOL)
        except Undecodable as e:
            return self._bad(e.reason)
        with self._lock:
            self._estop = bool(m.data)

    # -- the loop -----------------------------------------------------------------------------------
    def command(self) -> tuple[float, float]:
        """The velocity the base obeys now."""
        with self._lock:
            now = self.sim.clock_ns
            if self._estop or (self._arm_until_ns is not None and now < self._arm_until_ns):
                return 0.0, 0.0
            if self._cmd_ns is None or now - self._cmd_ns > self.deadman_ns:
                if self._cmd != (0.0, 0.0):
                    self.stats.deadman_stops += 1
                    self._cmd = (0.0, 0.0)
                return 0.0, 0.0
            return self._cmd

    def run(self, stop: threading.Event, duration_s: float | None = None) -> RobotStats:
        sim = self.sim
        t0_ns = sim.clock_ns
        wall0 = time.perf_counter()
        due = {k: t0_ns for k in self.periods_ns}
        end_ns = None if duration_s is None else t0_ns + int(duration_s * 1e9)
        while not stop.is_set():
            kind = min(due, key=lambda k: (due[k], k))
            t_ns = due[kind]
            if end_ns is not None and t_ns > end_ns:
                break
            wait = wall0 + (t_ns - t0_ns) / 1e9 / self.rate - time.perf_counter()
            if wait > 0:
                if stop.wait(wait):
                    break
            late_ns = (time.perf_counter() - wall0) * self.rate * 1e9 - (t_ns - t0_ns)
            if t_ns > sim.clock_ns:
                v, w = self.command()
                sim.advance(v, w, (t_ns - sim.clock_ns) / 1e9)
                sim.clock_ns = t_ns  # the exact integer clock despite float seconds
            due[kind] = t_ns + self.periods_ns[kind]
            if kind == "odom":
                self._publish(TOPIC_CLOCK, self.codec.clock(t_ns), CLOCK)
                if not self._silent("odometry", t_ns):
                    self._publish_odom(t_ns)
                self._serve_arm(t_ns)
            elif kind == "lidar":
                self._publish(TOPIC_SCAN, self.codec.msgs.scan(sim.scan(), cam.LASER_FRAME, self.periods_ns["lidar"] / 1e9), SCAN)
            elif kind == "camera":
                if self._silent("camera", t_ns):
                    pass
                elif late_ns > self.periods_ns["camera"] / 2:
                    self.stats.camera_skipped += 1
                else:
                    self._publish_camera(t_ns)
            elif kind == "latched":
                M = self.codec.msgs
                self._publish(TOPIC_TF_STATIC, M.tf([(t_ns, p, c, tf) for p, c, tf in cam.static_tf_chain()]), TF)
                self._publish(TOPIC_WORLD, M.string(self._world_json), STRING)
            elif kind == "state":
                self._save()
        self._save()
        return self.stats

    def _silent(self, sensor: str, t_ns: int) -> bool:
        if self._first_cmd_ns is None:
            return False
        since = t_ns - self._first_cmd_ns
        return any(k == sensor and a <= since < b for k, a, b in self.faults)

    # -- outputs ------------------------------------------------------------------------------------
    def _publish(self, topic: str, msg, msgtype: str) -> None:
        self.t.publish(topic, self.codec.encode(msg, msgtype))

    def _tf(self, t_ns: int):
        return self.codec.msgs.tf([(t_ns, "map", "odom", self.sim.map_to_odom), (t_ns, "odom", cam.BASE_FRAME, self.sim.odom_pose)])

    def _publish_odom(self, t_ns: int) -> None:
        sim, M = self.sim, self.codec.msgs
        v, w = sim.velocity
        self._publish(TOPIC_ODOM, M.odometry(t_ns, sim.odom_pose, v, w), ODOMETRY)
        self._publish(TOPIC_TF, self._tf(t_ns), TF)

    def _publish_camera(self, t_ns: int) -> None:
        sim, M = self.sim, self.codec.msgs
        res = sim.render()
        depth_mm = np.clip(np.rint(res.depth * 1000.0), 0, 65535).astype(np.uint16)
        self._publish(TOPIC_TF, self._tf(t_ns), TF)
        self._publish(TOPIC_INFO, M.camera_info(t_ns, cam.OPTICAL_FRAME, sim.intrinsics), CAMERA_INFO)
        self._publish(TOPIC_DEPTH, M.image(t_ns, cam.OPTICAL_FRAME, depth_mm, "16UC1", TOPIC_DEPTH), IMAGE)
        self._publish(TOPIC_RGB, M.image(t_ns, cam.OPTICAL_FRAME, res.rgb, "rgb8", TOPIC_RGB), IMAGE)
        self.stats.camera_frames += 1

    # -- the arm ------------------------------------------------------------------------------------
    def _serve_arm(self, t_ns: int) -> None:
        if self._arm_reply is not None:
            req, answer = self._arm_reply
            if self._arm_until_ns is None or t_ns >= self._arm_until_ns:
                req.reply(bytes(self.codec.encode(self.codec.msgs.string(json.dumps(answer)), STRING)))
                self._arm_reply = None
            return
        asked = self._arm_poll()
        if asked is None:
            return
        req = asked
        self.stats.arm_requests += 1
        try:
            ask = json.loads(self.codec.decode(req.payload, STRING).data)
            kind, cls = str(ask["behavior"]), str(ask["target_class"])
        except (Undecodable, ValueError, KeyError, TypeError):
            self._bad("bad_arm_request")
            req.reply(bytes(self.codec.encode(self.codec.msgs.string(json.dumps({"success": False, "reason": "bad request"})), STRING)))
            return
        answer = self.grasp(kind, cls)
        with self._lock:
            self._arm_until_ns = t_ns + int(answer["duration_s"] * 1e9)
        self._arm_reply = (req, answer)

    def grasp(self, kind: str, cls: str) -> dict:
        """What the arm does for ``kind`` on the nearest true object of class ``cls`` ahead."""
        tp = self.sim.true_pose
        x, y, yaw = tp.translation[0], tp.translation[1], tp.yaw
        best = None
        for o in self.world.objects:
            if o.class_name != cls or o.id in self.sim.taken:
                continue
            d = math.hypot(o.position[0] - x, o.position[1] - y)
            bearing = (math.atan2(o.position[1] - y, o.position[0] - x) - yaw + math.pi) % (2 * math.pi) - math.pi
            if d <= MAX_APPROACH_M and abs(bearing) < math.radians(45) and (best is None or d < best[0]):
                best = (d, o.id)
        arm = ARM_S.get(kind, 0.0)
        if best is None:
            return {"success": False, "object": None, "duration_s": arm, "reason": f"no {cls} within reach ahead"}
        arm += max(0.0, best[0] - GRASP_DISTANCE_M) / APPROACH_SPEED_MPS
        self.sim.take(best[1])  # in the gripper: the cameras no longer see it where it was
        return {"success": True, "object": best[1], "distance_m": round(best[0], 3), "duration_s": arm}

    # -- state --------------------------------------------------------------------------------------
    def _save(self) -> None:
        if self.state_path is None:
            return
        s = self.sim
        tp, op = s.true_pose, s.odom_pose
        write_json_atomic(self.state_path, {"world": self.world.name,
                                            "true": [tp.translation[0], tp.translation[1], tp.yaw],
                                            "odom": [op.translation[0], op.translation[1], op.yaw],
                                            "clock_ns": s.clock_ns, "wall_time": time.time(), "rate": self.rate,
                                            "taken": list(s.taken)})

    @staticmethod
    def _read_state(path: Path) -> dict:
        """The state file a previous run wrote, checked: a damaged one is refused, naming what is wrong,
        rather than resumed from (or overwritten: the user may want it back)."""
        try:
            d = json.loads(path.read_text(encoding="utf-8"))
            if not isinstance(d, dict):
                raise ValueError("not a JSON object")
            if d.get("world") is not None:
                for key in ("true", "odom"):
                    v = d[key]
                    if not (isinstance(v, list) and len(v) == 3 and all(math.isfinite(float(x)) for x in v)):
                        raise ValueError(f"'{key}' must be [x, y, yaw]")
                int(d["clock_ns"]), float(d["wall_time"]), float(d.get("rate", 1.0))
        except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as e:
            what = f"missing {e}" if isinstance(e, KeyError) else str(e)
            raise StateError(f"{path}: not a robot state file this robot can resume from ({what}); "
                             "move it away or give another --state") from None
        return d

    def _resume(self, d: dict) -> None:
        if d.get("world") != self.world.name:
            return
        s = self.sim
        # the simulator has no pose setter: its planar state is (x, y, yaw) lists, as the recorder uses them
        s._true, s._odom = [float(v) for v in d["true"]], [float(v) for v in d["odom"]]
        gap = max(0.0, time.time() - float(d["wall_time"])) * float(d.get("rate", self.rate))
        s.clock_ns = int(d["clock_ns"]) + int(gap * 1e9)
        taken = d.get("taken", [])
        for oid in taken if isinstance(taken, list) else []:  # what the arm took before the restart stays taken
            s.take(str(oid))
