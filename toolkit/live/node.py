"""The pipeline side of a live run: the one ``Pipeline`` object, driven by the newest robot frame.

Per cycle: the newest synchronized frame (``frames.Latest.take``: images never queue; frames replaced
before they were taken are dropped and counted) -> ``Pipeline.step`` -> the executive
(``planning.executive.Executive``) turns the chosen behavior into commands for at most the
speed limit's path -> the command gate (``safety``) plays them on the robot clock as ``/cmd_vel``.
The next frame is one stamped after the motion ended, as in the closed loop, so every decision
sees where the last one left the robot, and no frame that waited out a step, a motion, an
instruction or a hold is stepped on: the pipeline acts on the freshest frame. An instruction
(``--instruction`` or ``/instruction``) is given to ``Pipeline.instruct`` when the loop is free,
stamped with the robot clock then, before the first frame of its task is taken (its language and
re-analysis time are not part of a frame's latency).

The task logic around the executive is the closed loop's (``replay.closed_loop``: confirm a seen
target from its goal before the arm goes, discount places looked at in vain); what differs is that
the arm is the robot's (``/arm/execute``), and a task ends when the robot answers.

While data is stale, the e-stop is latched or the robot is gone, the gate holds the robot at zero,
the status says why, and no step is taken; the map is kept, and the loop carries on when fresh data
comes (a restarted robot included).
"""

from __future__ import annotations

import gc
import json
import threading
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from ..config import RunConfig
from ..errors import AptkError
from ..messages import StepResult
from ..planning.controller import Controller
from ..planning.executive import Executive
from ..replay.closed_loop import task_step
from ..replay.metrics import RunMetrics, TaskRecord
from ..sim.messages_ros import STRING
from ..sim.record import TOPIC_INSTRUCTION
from .codec import Codec, Undecodable
from .memory import TRIM_EVERY_CYCLES, heap_stats, release_free
from .frames import SUBSCRIBED, Latest
from .outputs import marker_array
from .recorder import Recorder
from .safety import CommandGate, Limits
from .topics import BY_NAME, MARKER_ARRAY, SERVICE_ARM, TOPIC_MAP, TOPIC_STATUS
from .transport import Transport

if TYPE_CHECKING:
    from ..pipeline.core import Pipeline

STATUS_PERIOD_S = 0.5  # wall seconds between status messages while nothing else happens
CYCLES_KEPT = 20_000  # per-cycle timings kept for the result's percentiles (a long run stays bounded)
# pose nodes each map particle keeps (RunConfig.pose_window): a live run has no end, and a pose graph
# that keeps every pose grows in memory and update cost with it; 120 bounds a layer's graph near 1.5 MB
LIVE_POSE_WINDOW = 120


@dataclass(frozen=True)
class CycleTiming:
    """Where one decision's latency went: the frame's age when taken (render, transport, sync), the
    step, the executive, the wall time from the frame taken to its first /cmd_vel out (``in_node_s``:
    the step, the executive and the rest of this process's work), and the frame stamp -> first
    /cmd_vel latency (robot seconds; None if no command went out)."""

    stamp_ns: int
    age_s: float | None
    step_s: float
    decide_s: float
    in_node_s: float | None
    latency_s: float | None
    step_cpu_s: float = 0.0  # this process's CPU time over the step (detector workers and transport threads included)
    stages_s: tuple[tuple[str, float], ...] = ()  # the step's stages (``StepResult.timings_s``)


class LiveError(AptkError):
    """A live run cannot start or go on (no world or bounds from the robot, no robot at all)."""


def make_pipeline(config: RunConfig, bounds, sensing_range: float):
    """The Pipeline a live run drives, built the way the closed loop builds it (also for ``check``)."""
    from ..pipeline.core import Pipeline
    from ..planning.goals import ViewGeometry
    from ..sim.camera import camera_in_base, default_intrinsics

    view = ViewGeometry.from_mount(camera_in_base(), default_intrinsics(config.image_width, config.image_height))
    return Pipeline(config, bounds, sensing_range=sensing_range, view=view)


def map_upkeep(pipe) -> None:
    """What the map's update left for later (the new keyframe's PNG, the pose window's marginalization),
    done once a cycle's command is out: off the frame-to-command path, and at the point the map would
    do it anyway (before its next change), so ``check`` stepping the recording calls it there too."""
    from ..mapping.semantic_map import SemanticMap

    if isinstance(pipe.map, SemanticMap):
        pipe.map.upkeep()


@dataclass
class TaskState:
    text: str
    record: TaskRecord
    start_ns: int
    unconfirmed: int = 0


@dataclass
class LiveResult:
    metrics: RunMetrics
    entry: dict[str, Any]
    interrupted: bool = False


def tail_breakdown(cycles: list[CycleTiming], share: float = 0.1) -> dict[str, Any] | None:
    """Where the slowest decisions' time went: the mean of each part (the frame's age, the step's wall
    and CPU time, each stage) over the slowest ``share`` of the cycles by latency, beside the same over
    all cycles; a step whose wall time is far above its CPU time waited for the cores, not for work."""
    done = [c for c in cycles if c.latency_s is not None]
    if len(done) < 10:
        return None
    slow = sorted(done, key=lambda c: c.latency_s or 0.0)[-max(1, int(len(done) * share)):]

    def means(cs: list[CycleTiming]) -> dict[str, float]:
        m = {"latency_s": float(np.mean([c.latency_s or 0.0 for c in cs])), "age_s": float(np.mean([c.age_s or 0.0 for c in cs])),
             "step_s": float(np.mean([c.step_s for c in cs])), "step_cpu_s": float(np.mean([c.step_cpu_s for c in cs]))}
        for name in sorted({k for c in cs for k, _v in c.stages_s}):
            m[f"stage_{name}_s"] = float(np.mean([dict(c.stages_s).get(name, 0.0) for c in cs]))
        return m

    return {"share": share, "cycles": len(slow), "slowest": means(slow), "all": means(done)}


def _pct(values, q: float) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.percentile(np.asarray(v, float), q)) if v else None


def world_from_json(text: str):
    from ..sim.world import parse_world_text

    d = json.loads(text)
    return parse_world_text(json.dumps(d.get("spec", d)), "/sim/world")


@dataclass(frozen=True)
class Decision:
    commands: tuple
    status: str  # the executive's, or "confirming"
    arm: bool  # at a confirmed seen target: the arm goes after the commands (the final turn)
    path: tuple = ()


def decide(pipe, ex: Executive, task: TaskState, res, frame) -> Decision:
    """The executive's motion and the closed loop's task rules after a step (``closed_loop.task_step``).
    ``check`` calls it too, so a recording steps to the same decisions."""
    top = pipe.top_world()
    robot = res.robot_pose or frame.base_pose
    motion = ex.act(robot, res.behavior, top.objects if top else ())
    ts = task_step(pipe, ex, res, frame, robot, motion, task.unconfirmed)
    task.unconfirmed = ts.unconfirmed
    return Decision(tuple(ts.motion.commands), str(ts.motion.status), ts.arm, tuple(motion.path))


class PipelineNode:
    def __init__(self, transport: Transport, config: RunConfig, *, bounds=None, sensing_range: float | None = None,
                 record: str | Path | None = None, force: bool = False, limits: Limits | None = None,
                 pipeline_factory: Callable | None = None, logger=None) -> None:
        self.t, self.config = transport, config
        self.codec = Codec()
        self.recorder = Recorder(record, force=force) if record else None
        self.latest = Latest(self.codec, on_raw=self._record_in)
        self.gate = CommandGate(self.latest, self._send, self.codec, limits)
        self.bounds, self.sensing_range = bounds, sensing_range
        self.factory = pipeline_factory or make_pipeline
        self.logger = logger
        self.pipe: Pipeline | None = None
        self.metrics = RunMetrics(config.mode)
        self.state = "starting"
        self.events: deque = deque(maxlen=50)
        self._status_wall = 0.0
        self._last_motion = ""
        self._last_res: StepResult | None = None
        self._t0_ns: int | None = None
        self.task: TaskState | None = None
        self.cycle_log: deque[CycleTiming] = deque(maxlen=CYCLES_KEPT)
        self._age_s: float | None = None  # the frame being stepped on: its age when taken
        self._taken_wall = 0.0  # perf_counter when it was taken
        self._first_latency: float | None = None
        self._first_wall: float | None = None  # perf_counter when its first command went out
        self.grasped: list[str | None] = []  # the object the robot's arm reported, one per ended task
        self._since_trim = 0
        self.trim_s_max = 0.0  # the longest hand-back of the allocator's free pages (``memory.release_free``)
        for topic in SUBSCRIBED:
            transport.subscribe(topic, self.latest.on_message)

    # -- i/o ------------------------------------------------------------------------------------------
    def _record_in(self, topic: str, msgtype: str, _data: bytes, msg) -> None:
        if self.recorder is not None and topic != TOPIC_INSTRUCTION:  # instructions: when they take effect
            self.recorder.write(topic, msgtype, msg, self.latest.clock_ns)

    def _send(self, topic: str, data: bytes | bytearray, msg) -> None:
        self.t.publish(topic, data)
        if self.recorder is not None:
            self.recorder.write(topic, BY_NAME[topic].msgtype, msg, self.latest.now_ns())

    def _publish(self, topic: str, msg, msgtype: str) -> None:
        self._send(topic, self.codec.encode(msg, msgtype), msg)

    def status(self, extra: dict | None = None) -> dict:
        c = self.latest.counters
        res = self._last_res
        d: dict[str, Any] = {
            "stamp_ns": self.latest.now_ns(), "mode": self.config.mode, "state": self.state,
            "task": self.task.text if self.task else None, "tasks_done": sum(1 for t in self.metrics.tasks if t.time_s is not None),
            "cycles": self.metrics.frames, "dropped_frames": c.dropped_frames, "bad_messages": dict(c.bad),
            "held": self.gate.reason, "motion": self._last_motion,
            **self._keyframe_counts(), **heap_stats(),
        }
        if res is not None:
            b = res.behavior
            d.update(frame_stamp_ns=res.stamp_ns, timings_s={k: round(v, 5) for k, v in res.timings_s.items()},
                     detections=[[x.class_name, round(float(x.score), 4)] + [round(float(v), 2) for v in x.box] for x in res.detections],
                     behavior=None if b is None else {"type": b.type, "target": b.target, "target_class": b.target_class,
                                                      "p": round(b.probability, 4), "predicted": b.target_is_predicted,
                                                      "goal": None if b.goal is None else [round(v, 3) for v in b.goal]})
        lat = self.gate.stats.latencies_s
        if lat:
            d["latency_s"] = round(lat[-1], 4)
        if extra:
            d.update(extra)
        return d

    def publish_status(self, extra: dict | None = None) -> None:
        self._status_wall = time.monotonic()
        self._publish(TOPIC_STATUS, self.codec.msgs.string(json.dumps(self.status(extra), separators=(",", ":"))), STRING)

    # -- start ----------------------------------------------------------------------------------------
    def _wait_world(self, stop: threading.Event, timeout_s: float) -> None:
        t_end = time.monotonic() + timeout_s
        while self.bounds is None and not stop.is_set():
            if self.latest.world is not None:
                world = world_from_json(self.latest.world)
                self.bounds = tuple(world.bounds)
                self.sensing_range = self.sensing_range or world.sensing_range
                break
            if time.monotonic() > t_end:
                raise LiveError(f"no /sim/world from the robot in {timeout_s:.0f} s; is `aptk live robot` running at "
                                "the --connect endpoint? For a real robot pass --bounds XMIN,YMIN,XMAX,YMAX")
            self.latest.wait(0.2)

    # -- the loop -------------------------------------------------------------------------------------
    def run(self, instructions: list[str], stop: threading.Event, *, max_tasks: int | None = None,
            timeout_s: float | None = None, world_timeout_s: float = 60.0) -> LiveResult:
        t_wall0 = time.monotonic()
        pending: deque[str] = deque(instructions)
        self.gate.start()
        interrupted = False
        try:
            self._wait_world(stop, world_timeout_s)
            if stop.is_set():
                raise KeyboardInterrupt
            self.sensing_range = self.sensing_range or 4.5
            pipe = self.pipe = self.factory(self.config, self.bounds, self.sensing_range)
            # the models, vocabularies and typestore (some 260,000 objects) never die: out of the cyclic
            # collector's way, so that a full collection cannot stall a cycle for tens of milliseconds
            gc.collect()
            gc.freeze()
            self.publish_status({"run": self.run_info()})  # what ``check`` needs to build the same pipeline
            ex = Executive(pipe.grid, Controller(max_step_m=self.config.speed_limit_m_per_cycle), bumps=pipe.bumps)
            after_ns = -1
            done = 0
            held = False
            while not stop.is_set():
                if timeout_s is not None and time.monotonic() - t_wall0 > timeout_s:
                    self.events.append("timeout")
                    break
                with self.latest.lock:
                    while self.latest.instructions:
                        pending.append(self.latest.instructions.popleft())
                if self.task is None and not pending:
                    if max_tasks is not None and done >= max_tasks:
                        break
                    self.state = "idle"
                    self._tick_status()
                    self.latest.wait(0.1)
                    continue
                hold = self.gate.hold_reason()
                if hold:
                    self.gate.set(0.0, 0.0)
                    if self.state != hold:
                        self.events.append(hold)
                    self.state = hold
                    self._tick_status()
                    self.latest.wait(0.05)
                    held = True
                    continue
                if held:  # the frames that waited out the hold are old: the next one that comes
                    held = False
                    after_ns = max(after_ns, self.latest.now_ns() or after_ns)
                if self.task is None:  # instruct first (language, re-analysis), then a frame newer than that
                    stamp = self.latest.now_ns() or after_ns
                    self._start_task(pipe, pending.popleft(), stamp)
                    # the robot clock is re-anchored as /clock arrives and may step back a little: a frame
                    # stepped on must still be newer than the instruction's stamp (a replay applies it there)
                    after_ns = max(after_ns, stamp, self.latest.now_ns() or after_ns)
                    continue
                task = self.task
                frame = self.latest.take(after_ns)
                if frame is None:
                    self.latest.wait(0.02)
                    continue
                taken = self.latest.now_ns()
                self._taken_wall = time.perf_counter()
                self._age_s = (taken - frame.stamp_ns) / 1e9 if taken is not None else None
                if self._t0_ns is None:
                    self._t0_ns = frame.stamp_ns
                self.state = "running"
                after_ns = frame.stamp_ns
                outcome = self._cycle(pipe, ex, task, frame)
                if outcome in ("done", "failed"):
                    done += 1
                    self.task = None
                now = self.latest.now_ns()
                after_ns = max(after_ns, now if now is not None else after_ns)
        except KeyboardInterrupt:
            interrupted = True
        except BaseException:
            self.gate.stop()
            if self.recorder is not None:
                self.recorder.abort()  # a crash leaves no half recording
            raise
        self.gate.stop()
        if self.recorder is not None:
            self.recorder.close()  # an interrupted run's recording is complete up to the interruption
        if self.pipe is not None:
            self.pipe.close()
        interrupted = interrupted or stop.is_set()
        return LiveResult(self.metrics, self.entry(time.monotonic() - t_wall0), interrupted)

    def _tick_status(self) -> None:
        if time.monotonic() - self._status_wall >= STATUS_PERIOD_S:
            self.publish_status()

    def _rel_s(self, ns: int) -> float:
        return (ns - (self._t0_ns or ns)) / 1e9

    def _start_task(self, pipe: Pipeline, text: str, stamp_ns: int) -> TaskState:
        ires = pipe.instruct(text, stamp_ns)
        if self.recorder is not None:  # logged at the stamp of the frame it precedes, so a replay applies it there
            self.recorder.write(TOPIC_INSTRUCTION, STRING, self.codec.msgs.string(text), stamp_ns)
        if self._t0_ns is None:
            self._t0_ns = stamp_ns
        rec = TaskRecord(text, start_s=self._rel_s(stamp_ns))
        self.metrics.tasks.append(rec)
        self.metrics.reanalysis_s += ires.reanalysis_s
        self.task = TaskState(text, rec, stamp_ns)
        self.events.append(f"instruction {text!r}: detectors {list(ires.detectors)}")
        if self.logger is not None:
            self.logger.log_text(self._rel_s(stamp_ns), f"instruction: {text!r} -> detectors {list(ires.detectors)}")
        return self.task

    def _cycle(self, pipe: Pipeline, ex: Executive, task: TaskState, frame) -> str:
        """One perception cycle and its motion; returns "moving", "done" or "failed"."""
        cpu0 = time.process_time()
        res = pipe.step(frame)
        step_cpu = time.process_time() - cpu0
        self.metrics.on_step(res)
        task.record.cycles += 1
        self._last_res = res
        t0 = time.perf_counter()
        dec = decide(pipe, ex, task, res, frame)
        decide_s = time.perf_counter() - t0
        self._last_motion = dec.status
        self._first_latency, self._first_wall = None, None

        def report() -> None:  # once the first command is out: status, map and viewer cost no latency
            map_upkeep(pipe)
            self._since_trim += 1
            if self._since_trim >= TRIM_EVERY_CYCLES:  # RSS follows the heap in use, not its high-water mark
                self._since_trim = 0
                self.trim_s_max = max(self.trim_s_max, release_free())
            self.publish_status()
            top = pipe.top_world()
            target = res.behavior.target if res.behavior else None
            self._publish(TOPIC_MAP, marker_array(self.codec, top, res.stamp_ns, target), MARKER_ARRAY)
            if self.logger is not None:
                self.logger.log_step(self._rel_s(frame.stamp_ns), frame, res, hypotheses=res.hypotheses, plan=dec.path,
                                     robot_pose=res.robot_pose or frame.base_pose)

        self._play(dec.commands, frame.stamp_ns, report)
        in_node = None if self._first_wall is None else self._first_wall - self._taken_wall
        self.cycle_log.append(CycleTiming(int(frame.stamp_ns), self._age_s, float(res.timings_s.get("cycle", 0.0)), decide_s,
                                          in_node, self._first_latency, step_cpu,
                                          tuple((k, float(v)) for k, v in res.timings_s.items() if k != "cycle")))
        if dec.arm:
            return self._arm(pipe, res, task)
        if task.record.cycles >= self.config.max_cycles:
            self._finish(task, False, "no target reached in max_cycles")
            return "failed"
        return "moving"

    def _play(self, cmds, cause_ns: int, started: Callable[[], None]) -> bool:
        """Send each (v, w, dt) for dt of robot time, calling ``started`` once the first is out; False
        when a hold (stale, e-stop) cut it short."""
        first = True
        if not cmds:
            self._first_latency = self.gate.set(0.0, 0.0, cause_ns)
            self._first_wall = time.perf_counter()
            started()
            return True
        for c in cmds:
            start = self.latest.now_ns()
            if start is None:
                started()
                return False
            lat = self.gate.set(c.v_mps, c.w_radps, cause_ns if first else None)
            if first:
                self._first_latency, self._first_wall = lat, time.perf_counter()
                started()
                start = self.latest.now_ns() or start  # the time spent reporting is not taken from the motion
            first = False
            end = start + int(c.dt_s * 1e9)
            while True:
                now = self.latest.now_ns()
                if now is None or now >= end:
                    break
                if self.gate.hold_reason():
                    self.gate.set(0.0, 0.0)
                    return False
                time.sleep(min(0.005, max(0.0005, (end - now) / 1e9 / max(self.latest.rate, 1e-3))))
            self.metrics.motion_s += c.dt_s
            self.metrics.distance_m += abs(c.v_mps) * c.dt_s
        self.gate.set(0.0, 0.0)
        return True

    def _arm(self, pipe: Pipeline, res, task: TaskState) -> str:
        b = res.behavior
        if b.type == "navigate":
            self._finish(task, True, "arrived", chosen=b.target)
            return "done"
        self.state = "arm"
        self.publish_status()
        ask = json.dumps({"behavior": b.type, "target_class": b.target_class, "target": b.target,
                          "goal": list(b.goal) if b.goal else None})
        rate = max(self.latest.rate, 1e-3)
        reply = self.t.request(SERVICE_ARM, self.codec.encode(self.codec.msgs.string(ask), STRING), 60.0 / rate + 5.0)
        if reply is None:
            self.events.append("arm: no answer from the robot; trying again from the next frame")
            return "moving"
        try:
            ans = json.loads(self.codec.decode(reply, STRING).data)
        except (Undecodable, ValueError):
            self.latest.bad("bad_arm_reply")
            return "moving"
        task.record.arm_s = float(ans.get("duration_s", 0.0))
        if ans.get("success") and pipe.best is not None:  # in the gripper: the map lets go of it (and its look-alikes)
            pipe.took(pipe.best.target)
        self._finish(task, bool(ans.get("success")), ans.get("reason", "grasped"), chosen=b.target, grasped=ans.get("object"))
        return "done" if ans.get("success") else "failed"

    def _finish(self, task: TaskState, ok: bool, why: str, chosen: str = "", grasped: str | None = None) -> None:
        rec, now = task.record, self.latest.now_ns() or task.start_ns
        time_s = (now - task.start_ns) / 1e9
        rec.success, rec.time_s, rec.chosen_target = bool(ok), time_s, chosen
        self.grasped.append(grasped)
        self.events.append(f"task {'done' if ok else 'FAILED'}: {task.text!r} in {time_s:.1f} s ({why})")
        self.state = "done" if ok else "failed"
        self.publish_status({"task_result": {"text": task.text, "success": bool(ok), "time_s": round(time_s, 3),
                                             "grasped": grasped, "why": why}})

    def _keyframe_counts(self) -> dict[str, int | None]:
        """The map's bounded stores against their bounds: keyframes, capacity and the bytes their images
        take (None for a store of another kind, which keeps its images elsewhere); the most pose nodes a
        particle's graph holds, and the pose window."""
        from ..mapping.keyframes import KeyframeStore

        from ..mapping.semantic_map import SemanticMap

        store = self.pipe.map.keyframes if self.pipe is not None else None
        smap = self.pipe.map if self.pipe is not None and isinstance(self.pipe.map, SemanticMap) else None
        return {"keyframes": len(store) if store is not None else 0, "keyframe_capacity": self.config.keyframe_capacity,
                "keyframe_bytes": store.nbytes if isinstance(store, KeyframeStore) else None,
                "pose_nodes": smap.pose_nodes() if smap is not None else None, "pose_window": self.config.pose_window}

    def cycle_timing(self) -> dict[str, Any]:
        """p50 and p99 of each part of the decisions' latency (the newest CYCLES_KEPT cycles): the frame's
        age when taken, the step, the executive, the latency, and the latency less the step (what the
        live path adds to the pipeline's own time)."""
        cyc = list(self.cycle_log)
        parts = {"age_s": [c.age_s for c in cyc], "step_s": [c.step_s for c in cyc], "executive_s": [c.decide_s for c in cyc],
                 "in_node_s": [c.in_node_s for c in cyc], "latency_s": [c.latency_s for c in cyc],
                 "latency_less_step_s": [c.latency_s - c.step_s for c in cyc if c.latency_s is not None],
                 "step_cpu_s": [c.step_cpu_s for c in cyc]}
        out: dict[str, Any] = {"cycles": len(cyc), **{f"{k}_p{q}": _pct(v, q) for k, v in parts.items() for q in (50, 99)}}
        out["tail"] = tail_breakdown(cyc)
        return out

    def run_info(self) -> dict:
        return {"config": self.config.to_dict(), "bounds": list(self.bounds), "sensing_range": self.sensing_range}

    # -- the result -----------------------------------------------------------------------------------
    def entry(self, wall_s: float, world: str | None = None) -> dict:
        from ..replay.results import run_entry

        lat = np.asarray(self.gate.stats.latencies_s, float)
        c = self.latest.counters
        counts = {"cycles": self.metrics.frames, "dropped_frames": c.dropped_frames, "bad_messages": dict(c.bad),
                  "received": dict(c.received), "commands_sent": self.gate.stats.sent,
                  "held_s": round(self.gate.stats.stale_s, 3), "wall_s": round(wall_s, 3),
                  "motion_s": self.metrics.motion_s, "distance_m": self.metrics.distance_m,
                  "latency_p50_s": float(np.percentile(lat, 50)) if len(lat) else None,
                  "latency_p99_s": float(np.percentile(lat, 99)) if len(lat) else None,
                  "frame_age_at_take_p50_s": _pct([c.age_s for c in self.cycle_log], 50),
                  "executive_p50_s": _pct([c.decide_s for c in self.cycle_log], 50),
                  "cycle_timing": self.cycle_timing(),
                  "recorded_messages": self.recorder.messages if self.recorder else 0,
                  "heap_release_s_max": round(self.trim_s_max, 5),
                  **self._keyframe_counts(), **heap_stats()}
        extra: dict[str, Any] = {"grasped": list(self.grasped), "events": list(self.events)}
        if self.pipe is None:  # stopped before the pipeline was built
            return {"mode": self.config.mode, "source": {"kind": "live", "world": world, "dataset": None},
                    "config": self.config.to_dict(), "table1": self.metrics.table1(), "tasks": [], "stages": {},
                    "counts": counts, "detectors": [], **extra}
        return run_entry("live", self.config, self.metrics, self.pipe, world=world, counts=counts, **extra)
