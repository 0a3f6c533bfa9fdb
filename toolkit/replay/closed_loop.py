"""The closed loop in the simulator: the paper's protocol, timed the way the robot would be.

Per perception cycle: the simulator renders a frame at its clock; the pipeline steps on it; the
executive turns the chosen behavior into commands for at most ``speed_limit_m_per_cycle`` of path.
The closed loop owns the clock: it charges the cycle's computing as its ``Clock`` says
(``toolkit.replay.compute``: this machine's wall time for the step and the planning, or a compute
profile's model of the robot's computer, ``RunConfig.compute``), then the motion time of the commands.
An instruction's own processing (language, re-analysis of past frames) is charged the same way.

A task ends when the executive is at the goal of a seen (not hypothesized) target that the frame
confirms (``_confirmed``), from two viewpoints at least ``VERIFY_BASELINE_M`` apart: after the first
confirmation the executive drives to a second stand-off on another side of the target
(``Executive.verify_target``) and the arm goes only if the frame there confirms it too. A detector
that fires on some other object from one side (a ball detector on a can) rarely does from the other;
when the second viewpoint cannot be reached the first view has to do. Grading the arrival (``_Episode.grade_arrival``): retrieve and pickup then
simulate the arm (no arm dynamics are modelled, ``arm_time_s``): the goal is a camera stand-off,
beyond the UR5's reach (0.85 m from its mount 0.30 m ahead of base_link), so the robot first creeps
straight ahead until the target is ``GRASP_DISTANCE_M`` from base_link (that distance at
``APPROACH_SPEED_MPS``), then ``ARM_S`` seconds of arm motion (unfold, grasp, lift; stow too for
retrieve). The grasp succeeds (``grasp_ok``) when the true target lies ahead (within 45 degrees of the
heading) and no farther than ``MAX_APPROACH_M``. The task counts as a success when the mapped target,
carried into the true map frame by the odometry error of the moment, lies within
``TARGET_TOLERANCE_M`` of the task's true target, the behavior type is the task's, and the grasp (if
any) succeeds. A successful grasp takes the object out of the simulated world (``Simulator.take``):
the next task's frames no longer show the ball the robot stowed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Protocol

from ..classes import CONTAINERS
from ..config import RunConfig
from ..messages import Frame, StepResult, WorldObject
from ..planning.controller import Command, Controller
from ..planning.executive import VERIFY_KEEP_M, Executive, Motion, MotionStatus
from ..progress import progress_bar
from ..transforms import Transform
from .compute import Clock, clock_for
from .metrics import RunMetrics, TaskRecord
from .results import run_entry

ARM_S = {"retrieve": 8.0, "pickup": 6.0, "navigate": 0.0}  # UR5 unfold, grasp, lift (and stow for retrieve)
GRASP_DISTANCE_M = 1.0  # target to base_link when the arm grasps: inside the reach of 0.30 + 0.85 m
APPROACH_SPEED_MPS = 0.3
MAX_APPROACH_M = 2.5
GRASP_BEARING_RAD = math.radians(45)
TARGET_TOLERANCE_M = 0.5
FIRST_COMMAND = "retrieve the ball inside the box"
CONFIRM_TRIES = 3  # arrivals at a seen target that the frame does not show before the place is discounted
CONFIRM_RADIUS_M = 0.5
CONFIRM_EXISTENCE = 0.8  # the arm goes only for a target the map believes real this surely,
CONFIRM_DETECTIONS = 3  # detected in at least this many frames (one strong false positive is not enough)
VERIFY_BASELINE_M = 0.6  # the two confirming viewpoints at least this far apart
VERIFY_HITS = 1  # frames at the second viewpoint that must confirm it (of CONFIRM_TRIES arrivals)
LOOK_RAD = (0.0, 0.3, -0.3)
MAX_LOOKS = 6  # cycles spent looking at one hypothesized target before its place is discounted
CONTAINER_MARGIN_M = 0.1  # a hypothesis this far past a seen container's half extent is still in it


class SimSource(Protocol):
    """What the closed loop needs of a simulator (``toolkit.sim.simulator.Simulator``)."""

    clock_ns: int

    @property
    def true_pose(self) -> Transform: ...

    @property
    def odom_pose(self) -> Transform: ...

    def frame(self) -> Frame: ...

    def advance(self, v_mps: float, w_radps: float, dt_s: float) -> bool: ...

    def take(self, object_id: str) -> bool: ...


@dataclass(frozen=True)
class CycleRecord:
    """One perception cycle's charge on the clock (the sweep re-prices runs from these)."""

    task: int
    compute_s: float
    motion_s: float
    detectors: tuple[str, ...]


@dataclass
class ClosedLoopRun:
    mode: str
    world: str
    metrics: RunMetrics
    entry: dict[str, Any]
    trajectory: list[tuple[float, float, float]] = field(default_factory=list)  # true x, y, t_s
    cycles: list[CycleRecord] = field(default_factory=list)
    reanalyses: list[tuple[int, int, tuple[str, ...]]] = field(default_factory=list)  # task, keyframes, detectors

    def ledger(self) -> dict[str, Any]:
        """What the clock charged, per task, in a form a different profile can re-price
        (``toolkit.replay.paired.reprice``): cycles by detector set, compute and the re-analysis."""
        tasks = []
        for k, t in enumerate(self.metrics.tasks):
            sets: dict[str, int] = {}
            for c in self.cycles:
                if c.task == k:
                    key = ",".join(c.detectors)
                    sets[key] = sets.get(key, 0) + 1
            re = [(f, list(d)) for tk, f, d in self.reanalyses if tk == k]
            tasks.append({"time_s": t.time_s, "success": t.success,
                          "compute_s": sum(c.compute_s for c in self.cycles if c.task == k),
                          "detector_sets": sets, "reanalysis": re})
        return {"tasks": tasks}


def protocol(world) -> list:
    """The paper's protocol for ``world``: the ball command first, then the world's second command."""
    tasks = list(world.tasks)
    first = [t for t in tasks if t.text.strip().lower() == FIRST_COMMAND]
    rest = [t for t in tasks if t not in first]
    return (first[:1] + rest[:1]) if first else tasks[:2]


def arm_time_s(behavior_type: str, reach_m: float) -> float:
    """The arm model: creep to ``GRASP_DISTANCE_M`` of the target, then the UR5's fixed motion time."""
    arm = ARM_S.get(behavior_type, 0.0)
    if arm > 0:
        arm += max(0.0, reach_m - GRASP_DISTANCE_M) / APPROACH_SPEED_MPS
    return arm


def grasp_ok(truth: WorldObject | Any, robot: Transform) -> bool:
    """The grasp check: the true target ahead of the robot and within ``MAX_APPROACH_M``."""
    dx, dy = truth.position[0] - robot.translation[0], truth.position[1] - robot.translation[1]
    bearing = math.atan2(dy, dx) - robot.yaw
    bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
    return math.hypot(dx, dy) <= MAX_APPROACH_M and abs(bearing) < GRASP_BEARING_RAD


def _truth_of(sim: SimSource, believed_pose: Transform, obj: WorldObject) -> tuple[float, float]:
    """A point of the robot's map carried into the true map frame: its offset from the robot's own pose
    estimate, applied to the true pose (the localization error of this moment)."""
    corr = sim.true_pose @ believed_pose.inverse()
    p = corr.apply([obj.position[0], obj.position[1], obj.position[2]])
    return float(p[0]), float(p[1])


def _turned_by(motion: Motion) -> float:
    return float(sum(c.w_radps * c.dt_s for c in motion.commands))


def _confirmed(res: StepResult, frame: Frame, robot: Transform, best) -> bool:
    """Does this frame hold a detection of the chosen target (same class, lifted within
    ``CONFIRM_RADIUS_M`` of it), and does the map believe the target real (existence at least
    ``CONFIRM_EXISTENCE``, from at least ``CONFIRM_DETECTIONS`` frames)? Observations are in the
    step's frame pose (``StepResult.observed_from``); the target is in the map's."""
    if best is None:
        return False
    t = best.target
    if t.existence < CONFIRM_EXISTENCE or t.detections < CONFIRM_DETECTIONS:
        return False
    # the observations were lifted in the pose the step saw (scan-matched when that is on), not the source's
    corr = robot @ (res.observed_from or frame.base_pose).inverse()
    for o in res.observations:
        if o.class_name != t.class_name:
            continue
        p = corr.apply(o.centroid)
        if math.hypot(p[0] - t.position[0], p[1] - t.position[1]) <= CONFIRM_RADIUS_M:
            return True
    return False


def in_seen_container(target: WorldObject, objects) -> bool:
    """Is ``target`` within the footprint of a seen container among ``objects`` (a ball hypothesized in a
    box the robot has seen)?"""
    x, y = float(target.position[0]), float(target.position[1])
    return any(not o.is_predicted and o.class_name in CONTAINERS
               and math.hypot(o.position[0] - x, o.position[1] - y) <= max(o.size[0], o.size[1]) / 2 + CONTAINER_MARGIN_M
               for o in objects)


@dataclass(frozen=True)
class TaskStep:
    """What the task rules make of one step's motion (``task_step``)."""

    motion: Motion  # the executive's, with the look-again turn added while confirming
    unconfirmed: int  # arrivals at the current seen target that no frame confirmed
    arm: bool  # arrived at a target this frame confirms: the arm goes
    warnings: tuple[str, ...] = ()


def task_step(pipe, ex: Executive, res: StepResult, frame: Frame, robot: Transform, motion: Motion,
              unconfirmed: int) -> TaskStep:
    """The task rules after a step, shared by the closed loop and the live node: at the goal of a seen
    target the arm goes only when this frame confirms it, else the robot looks again and after
    ``CONFIRM_TRIES`` the place is discounted; a hypothesized target looked at for ``MAX_LOOKS`` cycles,
    or a blocked goal, is given up (its place discounted). The pipeline is told what is being verified,
    so its policy holds that target until the second look is done (``Pipeline.verifying``)."""
    ts = _task_rules(pipe, ex, res, frame, robot, motion, unconfirmed)
    v = ex.verification  # cleared whenever the arm goes or the place is given up
    pipe.verifying((v.class_name, *v.target_xy) if v is not None else None)
    return ts


def _task_rules(pipe, ex: Executive, res: StepResult, frame: Frame, robot: Transform, motion: Motion,
                unconfirmed: int) -> TaskStep:
    arrived = motion.status is MotionStatus.ARRIVED and res.behavior is not None
    warnings: list[str] = []
    if arrived and _confirmed(res, frame, robot, pipe.best):
        assert pipe.best is not None
        v, t = ex.verification, pipe.best.target
        same = (v is not None and v.class_name == t.class_name
                and math.dist(v.target_xy, (float(t.position[0]), float(t.position[1]))) < VERIFY_KEEP_M)
        if same and v is not None and v.goal is None:
            ex.verification = None
            return TaskStep(motion, unconfirmed, True)
        if same and v is not None and math.dist(v.viewpoint, robot.translation[:2]) >= VERIFY_BASELINE_M:
            if v.hits + 1 >= VERIFY_HITS:
                ex.verification = None
                return TaskStep(motion, unconfirmed, True)
            ex.verification = replace(v, hits=v.hits + 1)
            yaw = robot.yaw + _turned_by(motion)  # the next frame from a slightly different bearing
            turn = ex.controller.turn(yaw, yaw + LOOK_RAD[1 + v.hits % 2] / 2)
            return TaskStep(replace(motion, status=MotionStatus.CONFIRMING, commands=ex.guard(robot, motion.commands + tuple(turn))),
                            unconfirmed, False)
        if not same:  # the first confirmation: look again from another side before the arm goes
            top = pipe.top_world()
            v = ex.verify_target(robot, t, top.objects if top else ())
            if v.goal is None:
                ex.verification = None
                return TaskStep(motion, unconfirmed, True)
            warnings.append(f"{t.class_name} at ({t.position[0]:.1f}, {t.position[1]:.1f}) confirmed; "
                            f"second look from ({v.goal[0]:.1f}, {v.goal[1]:.1f})")
        else:  # back at the first viewpoint (the second was left): it has to do
            ex.verification_unreachable()
        return TaskStep(replace(motion, status=MotionStatus.CONFIRMING), 0, False, tuple(warnings))
    if motion.status is MotionStatus.BLOCKED and ex.verification is not None and ex.verification.goal is not None:
        ex.verification_unreachable()  # the second viewpoint, not the target, is out of reach
        return TaskStep(replace(motion, status=MotionStatus.CONFIRMING), unconfirmed, False,
                        ("second viewpoint out of reach: the first view has to do",))
    if arrived:
        unconfirmed += 1
        if unconfirmed >= CONFIRM_TRIES and pipe.best is not None:
            pipe.mark_looked(pipe.best.target.position[:2], robot.translation[:2])
            ex.verification = None  # a place given up is not being verified any more
            unconfirmed = 0
            t = pipe.best.target
            warnings.append(f"{t.class_name} at ({t.position[0]:.1f}, {t.position[1]:.1f}) not confirmed from its goal")
        yaw = robot.yaw + _turned_by(motion)
        turn = ex.controller.turn(yaw, yaw + LOOK_RAD[unconfirmed % 3])
        motion = replace(motion, status=MotionStatus.CONFIRMING, commands=ex.guard(robot, motion.commands + tuple(turn)))
    if res.behavior is not None and ((motion.status is MotionStatus.LOOKING and ex.looks >= MAX_LOOKS)
                                     or motion.status is MotionStatus.BLOCKED):
        cand = pipe.best
        if cand is not None:
            goal = res.behavior.goal
            looking = motion.status is MotionStatus.LOOKING
            vp = robot.translation[:2] if looking or goal is None else goal[:2]
            t = cand.target
            where = f"{t.class_name}? at ({t.position[0]:.1f}, {t.position[1]:.1f}) for {ex.looks} cycles"
            top = pipe.top_world() if looking and t.is_predicted else None
            if (top is not None and in_seen_container(t, top.objects)
                    and pipe.look_from_another_side(t.position[:2], (float(vp[0]), float(vp[1])))):
                warnings.append(f"looked at {where}: not seen from ({vp[0]:.1f}, {vp[1]:.1f}), looking from another side")
            else:
                pipe.mark_looked(t.position[:2], vp)
                warnings.append(f"looked at {where}: not there")
        ex.reset_target()
    return TaskStep(motion, unconfirmed, False, tuple(warnings))


class _Episode:
    """One run of the protocol: the simulator, the pipeline, the executive and the clock together."""

    def __init__(self, world, config: RunConfig, sim: SimSource, pipe, clock: Clock, logger, quiet: bool) -> None:
        self.world, self.config, self.sim, self.pipe, self.clock = world, config, sim, pipe, clock
        self.logger, self.quiet = logger, quiet
        self.ex = Executive(pipe.grid, Controller(max_step_m=config.speed_limit_m_per_cycle), bumps=pipe.bumps)
        self.metrics = RunMetrics(config.mode)
        self.t0_ns = sim.clock_ns
        self.trajectory: list[tuple[float, float, float]] = []
        self.cycles: list[CycleRecord] = []
        self.reanalyses: list[tuple[int, int, tuple[str, ...]]] = []
        self.by_id = {o.id: o for o in world.objects}
        self._last_logged: tuple | None = None
        self.switches = 0  # cycles whose chosen target is another than the last cycle's (flip-flopping)
        self._last_target: tuple | None = None

    # -- the clock ------------------------------------------------------------------------------
    def now_s(self) -> float:
        return (self.sim.clock_ns - self.t0_ns) / 1e9

    def wait(self, seconds: float) -> None:
        if seconds > 0:
            self.sim.advance(0.0, 0.0, seconds)

    def drive(self, commands: tuple[Command, ...] | list[Command], *, stop_on_stall: bool = False) -> float:
        """Run the commands on the simulator; with ``stop_on_stall`` the rest of them are dropped once one
        is stopped by a collision (a path follower does not drive on with a turn that did not happen;
        the escapes of ``recovering`` run each command on its own)."""
        moved = 0.0
        for c in commands:
            ok = self.sim.advance(c.v_mps, c.w_radps, c.dt_s)
            self.metrics.motion_s += c.dt_s
            self.metrics.distance_m += abs(c.v_mps) * c.dt_s
            moved += c.dt_s
            if stop_on_stall and ok is False:
                break
        return moved

    def log(self, text: str, level: str = "INFO") -> None:
        if self.logger is not None:
            self.logger.log_text(self.now_s(), text, level=level)

    # -- tasks ----------------------------------------------------------------------------------
    def instruct(self, k: int, task) -> None:
        w0 = time.perf_counter()
        ires = self.pipe.instruct(task.text, self.sim.clock_ns)
        wall = time.perf_counter() - w0
        reanalysis = self.clock.reanalysis_s(ires.reanalysis_frames, ires.reanalysis_detectors, ires.reanalysis_s)
        self.wait(self.clock.instruction_s(wall - ires.reanalysis_s) + reanalysis)
        self.metrics.reanalysis_s += reanalysis  # past-observation analysis as the clock charges it
        if ires.reanalysis_frames:
            self.reanalyses.append((k, ires.reanalysis_frames, tuple(ires.reanalysis_detectors)))
        self.log(f"instruction {k + 1}: {task.text!r} -> detectors {list(ires.detectors)}"
                 + (f"; re-analyzed {sorted(ires.reanalyzed_classes)} in {ires.reanalysis_s:.2f} s" if ires.reanalysis_s else ""))

    def run_task(self, k: int, task) -> TaskRecord:
        """Instruct, then cycle until the task ends at a confirmed target or ``max_cycles`` run out."""
        rec = TaskRecord(task.text, task.behavior, task.target, start_s=self.now_s())
        self.metrics.tasks.append(rec)
        self.instruct(k, task)
        self._last_target = None
        unconfirmed = 0
        cfg = self.config
        with progress_bar(f"{cfg.mode.upper()} task {k + 1}", cfg.max_cycles, quiet=self.quiet, unit="cycles") as advance:
            for _ in range(cfg.max_cycles):
                frame = self.sim.frame()
                res = self.pipe.step(frame, odom_pose=self.sim.odom_pose)
                w0 = time.perf_counter()
                top = self.pipe.top_world()
                robot = res.robot_pose or frame.base_pose  # the pipeline's localization
                motion = self.ex.act(robot, res.behavior, top.objects if top else ())
                plan_s = time.perf_counter() - w0
                compute = self.clock.cycle_s(res.detectors, res.timings_s.get("cycle", 0.0) + plan_s)
                self.metrics.on_step(res, cycle_s=compute)
                rec.cycles += 1
                tp = self.sim.true_pose
                self.trajectory.append((tp.translation[0], tp.translation[1], self.now_s()))
                self._log_step(frame, res, motion, robot)
                self._count_switch(res)
                self.wait(compute)
                advance(1, status=str(motion.status))
                ts = task_step(self.pipe, self.ex, res, frame, robot, motion, unconfirmed)
                for w in ts.warnings:
                    self.log(w, "WARN")
                if ts.arm:
                    self.grade_arrival(k, task, rec, res, motion, robot)
                    self.cycles.append(CycleRecord(k, compute, 0.0, tuple(res.detectors)))
                    return rec
                motion, unconfirmed = ts.motion, ts.unconfirmed
                driven = self.drive(motion.commands, stop_on_stall=motion.status is not MotionStatus.RECOVERING)
                self.cycles.append(CycleRecord(k, compute, driven, tuple(res.detectors)))
        rec.success = False  # ran out of cycles
        self.log(f"task {k + 1} FAILED: no target reached in {cfg.max_cycles} cycles", "WARN")
        return rec

    def grade_arrival(self, k: int, task, rec: TaskRecord, res: StepResult, motion: Motion, robot: Transform) -> None:
        """The task ends here: where the mapped target truly is, the arm model and the grasp check."""
        b = res.behavior
        assert b is not None
        obj = self.pipe.best.target if self.pipe.best is not None else None
        # where the mapped target truly is, with the odometry error of this frame (before moving)
        mapped_true = _truth_of(self.sim, robot, obj) if obj is not None else None
        self.drive(motion.commands)  # the final turn to face the target
        tp = self.sim.true_pose
        truth = self.by_id.get(task.target)
        reach = math.hypot(truth.position[0] - tp.translation[0], truth.position[1] - tp.translation[1]) if truth else 0.0
        arm = arm_time_s(b.type, reach)
        self.wait(arm)
        rec.arm_s = arm
        rec.chosen_target = b.target
        ok = obj is not None and truth is not None and b.type == task.behavior
        if obj is not None and truth is not None and mapped_true is not None:
            rec.error_m = math.hypot(mapped_true[0] - truth.position[0], mapped_true[1] - truth.position[1])
            ok = ok and rec.error_m <= TARGET_TOLERANCE_M and obj.class_name == truth.class_name
            if arm > 0:
                ok = ok and grasp_ok(truth, tp)
        rec.success = bool(ok)
        if ok and arm > 0 and truth is not None and obj is not None:  # the arm has it: it is not where it was any more
            self.sim.take(truth.id)
            self.pipe.took(obj)
        rec.time_s = self.now_s() - rec.start_s
        err = rec.error_m if rec.error_m is not None else float("nan")
        self.log(f"task {k + 1} {'done' if ok else 'FAILED'}: {b.type} {b.target_class} in {rec.time_s:.1f} s "
                 f"(target error {err:.2f} m)", "INFO" if ok else "WARN")

    def _count_switch(self, res: StepResult) -> None:
        best = self.pipe.best
        if res.behavior is None or best is None:
            return
        t = best.target
        key = (res.behavior.type, t.class_name, t.is_predicted, float(t.position[0]), float(t.position[1]))
        last = self._last_target
        if last is not None and (last[:3] != key[:3] or math.dist(last[3:], key[3:]) > 1.0):
            self.switches += 1
        self._last_target = key

    def _log_step(self, frame: Frame, res: StepResult, motion: Motion, robot: Transform) -> None:
        if self.logger is None:
            return
        self.logger.log_step(self.now_s(), frame, res, hypotheses=res.hypotheses, plan=motion.path, robot_pose=robot)
        b = res.behavior
        key = (b.type, b.target, b.goal and tuple(round(v, 1) for v in b.goal[:2]), motion.status) if b else None
        if key != self._last_logged:
            self._last_logged = key
            if b is not None and b.goal is not None:
                self.log(f"{motion.status}: {b.type}({b.target_class} {b.target}{'?' if b.target_is_predicted else ''}) "
                         f"p={b.probability:.2f} goal ({b.goal[0]:.1f}, {b.goal[1]:.1f})")

    def entry(self) -> dict[str, Any]:
        m, pipe = self.metrics, self.pipe
        counts = {"cycles": m.frames, "motion_s": m.motion_s, "distance_m": m.distance_m,
                  "behavior_worlds": m.behavior_worlds, "sim_time_s": self.now_s(),
                  "compute_s": sum(c.compute_s for c in self.cycles), "bumps": len(pipe.bumps),
                  "target_switches": self.switches}
        return run_entry("closed_loop", self.config, m, pipe, world=self.world.name, counts=counts,
                         clock=self.clock.describe())


@dataclass(frozen=True)
class LoadedModels:
    """The trained language models and detector bank, loaded once for many episodes (a benchmark's):
    each ``Pipeline`` would otherwise open all its ONNX sessions and run them once (its warm-up),
    seconds per episode. The stages keep no state between episodes (the bank's thread pool is
    re-opened after ``close``), so an episode runs exactly as with freshly loaded models.
    ``snapshot`` copies the model folders first, so a retraining that rewrites them mid-run cannot mix
    two versions into one benchmark; ``version`` hashes what was loaded."""

    grounder: Any
    bank: Any
    version: str

    @classmethod
    def load(cls, snapshot: bool = True) -> "LoadedModels":
        import shutil
        import tempfile
        from pathlib import Path

        from ..nlu.grounder import Grounder
        from ..perception.bank import DetectorBank
        from ..sweep.keys import KEY_CHARS, model_dirs, tree_hash

        nlu_dir, det_dir = model_dirs()
        root = Path(tempfile.mkdtemp(prefix="aptk-models-")) if snapshot else None
        try:
            if root is not None:
                nlu_dir = Path(shutil.copytree(nlu_dir, root / "nlu"))
                det_dir = Path(shutil.copytree(det_dir, root / "detectors"))
            files = [(f"{d.name}/{p.relative_to(d)}", p) for d in (nlu_dir, det_dir) for p in d.rglob("*") if p.is_file()]
            version = tree_hash(files)[:KEY_CHARS]  # as sweep keys hash the model folders
            bank = DetectorBank.load(det_dir)
            for name in bank.names:  # open every session now: they live on without the snapshot's files
                bank.get(name).load()
            return cls(Grounder.load(nlu_dir), bank, version)
        finally:
            if root is not None:
                shutil.rmtree(root, ignore_errors=True)

    def pipeline_factory(self) -> Callable:
        """A ``run_closed_loop`` factory building the default pipeline around these models."""
        from ..pipeline.core import Pipeline

        def factory(config: RunConfig, world, view):
            return Pipeline(config, world.bounds, sensing_range=config.sensing_range_m or world.sensing_range, view=view,
                            grounder=self.grounder, bank=self.bank)

        return factory


def run_closed_loop(world, config: RunConfig, *, pipeline_factory: Callable | None = None, logger=None,
                    quiet: bool = True, tasks=None, simulator: SimSource | None = None,
                    clock: Clock | None = None) -> ClosedLoopRun:
    """Run ``config.mode`` on ``world`` through the protocol; returns the metrics and the result entry.
    ``clock`` overrides the one ``config.compute`` names (the crossover sweep's re-priced profiles)."""
    from ..pipeline.core import Pipeline
    from ..planning.goals import ViewGeometry
    from ..sim.camera import camera_in_base, default_intrinsics

    config = config.for_environment(world.environment)  # "auto": scan matching on indoors, open outdoors; the redraw outdoors
    sim = simulator
    if sim is None:
        from ..sim.simulator import Simulator

        sim = Simulator(world, seed=config.seed, width=config.image_width, height=config.image_height)
    view = ViewGeometry.from_mount(camera_in_base(), default_intrinsics(config.image_width, config.image_height))
    sensing = config.sensing_range_m or world.sensing_range
    if pipeline_factory is None:
        pipe = Pipeline(config, world.bounds, sensing_range=sensing, view=view)
    else:
        pipe = pipeline_factory(config, world, view)
    ep = _Episode(world, config, sim, pipe, clock or clock_for(config.compute), logger, quiet)
    try:
        for k, task in enumerate(list(tasks) if tasks is not None else protocol(world)):
            ep.run_task(k, task)
    finally:
        pipe.close()
    return ClosedLoopRun(config.mode, world.name, ep.metrics, ep.entry(), ep.trajectory, ep.cycles, ep.reanalyses)
