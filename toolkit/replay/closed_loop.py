"""The closed loop in the simulator: the paper's protocol, timed the way the robot would be.

Per perception cycle: the simulator renders a frame at its clock; the pipeline steps on it; the
executive turns the chosen behavior into commands for at most ``speed_limit_m_per_cycle`` of path.
The simulated clock advances by the wall time the cycle really took (pipeline step plus planning: a
slower EP loop makes EP slower, as on the robot), then by the motion time of the commands. An
instruction's own processing time (language, re-analysis of past frames) is added the same way.

A task ends when the executive is at the goal of a seen (not hypothesized) target. Retrieve and pickup
then simulate the arm (no arm dynamics are modelled): the goal is a camera stand-off, beyond the UR5's
reach (0.85 m from its mount 0.30 m ahead of base_link), so the robot first creeps straight ahead until
the target is ``GRASP_DISTANCE_M`` from base_link (that distance at ``APPROACH_SPEED_MPS``), then
``ARM_S`` seconds of arm motion (unfold, grasp, lift; stow too for retrieve) are added to the clock.
The grasp succeeds when the true target lies ahead (within 45 degrees of the heading) and no farther
than ``MAX_APPROACH_M``. The task counts as a success when the mapped target, carried into the true map
frame by the odometry error of the moment, lies within ``TARGET_TOLERANCE_M`` of the task's true
target, the behavior type is the task's, and the grasp (if any) succeeds.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any, Callable

from ..config import RunConfig
from ..messages import WorldObject
from ..planning.controller import Controller
from ..planning.executive import Executive
from ..progress import progress_bar
from .metrics import RunMetrics, TaskRecord

ARM_S = {"retrieve": 8.0, "pickup": 6.0, "navigate": 0.0}  # UR5 unfold, grasp, lift (and stow for retrieve)
GRASP_DISTANCE_M = 1.0  # target to base_link when the arm grasps: inside the reach of 0.30 + 0.85 m
APPROACH_SPEED_MPS = 0.3
MAX_APPROACH_M = 2.5
TARGET_TOLERANCE_M = 0.5
FIRST_COMMAND = "retrieve the ball inside the box"
CONFIRM_TRIES = 3  # arrivals at a seen target that the frame does not show before the place is discounted
CONFIRM_RADIUS_M = 0.5
CONFIRM_EXISTENCE = 0.8  # the arm goes only for a target the map believes real this surely,
CONFIRM_DETECTIONS = 3  # detected in at least this many frames (one strong false positive is not enough)
LOOK_RAD = (0.0, 0.3, -0.3)
MAX_LOOKS = 6  # cycles spent looking at one hypothesized target before its place is discounted


@dataclass
class ClosedLoopRun:
    mode: str
    world: str
    metrics: RunMetrics
    entry: dict[str, Any]
    trajectory: list[tuple[float, float, float]] = field(default_factory=list)  # true x, y, t_s


def protocol(world) -> list:
    """The paper's protocol for ``world``: the ball command first, then the world's second command."""
    tasks = list(world.tasks)
    first = [t for t in tasks if t.text.strip().lower() == FIRST_COMMAND]
    rest = [t for t in tasks if t not in first]
    return (first[:1] + rest[:1]) if first else tasks[:2]


def _truth_of(sim, believed_pose, obj: WorldObject) -> tuple[float, float]:
    """A point of the robot's map carried into the true map frame: its offset from the robot's own pose
    estimate, applied to the true pose (the localization error of this moment)."""
    corr = sim.true_pose @ believed_pose.inverse()
    p = corr.apply([obj.position[0], obj.position[1], obj.position[2]])
    return float(p[0]), float(p[1])


def _turned_by(motion) -> float:
    return float(sum(c.w_radps * c.dt_s for c in motion.commands))


def _confirmed(res, frame, robot, best) -> bool:
    """Does this frame hold a detection of the chosen target (same class, lifted within
    ``CONFIRM_RADIUS_M`` of it), and does the map believe the target real (existence at least
    ``CONFIRM_EXISTENCE``, from at least ``CONFIRM_DETECTIONS`` frames)? Observations are in the frame's pose; the target is in the map's."""
    if best is None:
        return False
    t = best.target
    if t.existence < CONFIRM_EXISTENCE or t.detections < CONFIRM_DETECTIONS:
        return False
    corr = robot @ frame.base_pose.inverse()
    for o in res.observations:
        if o.class_name != t.class_name:
            continue
        p = corr.apply(o.centroid)
        if math.hypot(p[0] - t.position[0], p[1] - t.position[1]) <= CONFIRM_RADIUS_M:
            return True
    return False


def run_closed_loop(world, config: RunConfig, *, pipeline_factory: Callable | None = None, logger=None,
                    quiet: bool = True, tasks=None, simulator=None) -> ClosedLoopRun:
    """Run ``config.mode`` on ``world`` through the protocol; returns the metrics and the result entry."""
    from ..pipeline.core import Pipeline
    from ..sim.camera import camera_in_base, default_intrinsics
    from ..planning.goals import ViewGeometry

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
    ex = Executive(pipe.grid, Controller(max_step_m=config.speed_limit_m_per_cycle), bumps=pipe.bumps)
    metrics = RunMetrics(config.mode)
    t0_ns = sim.clock_ns
    traj: list[tuple[float, float, float]] = []

    def now_s() -> float:
        return (sim.clock_ns - t0_ns) / 1e9

    def wait(seconds: float) -> None:
        if seconds > 0:
            sim.advance(0.0, 0.0, seconds)

    task_list = list(tasks) if tasks is not None else protocol(world)
    by_id = {o.id: o for o in world.objects}
    last_logged = None
    for k, task in enumerate(task_list):
        unconfirmed = 0
        rec = TaskRecord(task.text, task.behavior, task.target, start_s=now_s())
        metrics.tasks.append(rec)
        w0 = time.perf_counter()
        ires = pipe.instruct(task.text, sim.clock_ns)
        wait(time.perf_counter() - w0)
        metrics.reanalysis_s += ires.reanalysis_s
        if logger is not None:
            logger.log_text(now_s(), f"instruction {k + 1}: {task.text!r} -> detectors {list(ires.detectors)}"
                            + (f"; re-analyzed {sorted(ires.reanalyzed_classes)} in {ires.reanalysis_s:.2f} s" if ires.reanalysis_s else ""))
        with progress_bar(f"{config.mode.upper()} task {k + 1}", config.max_cycles, quiet=quiet, unit="cycles") as advance:
            for cycle in range(config.max_cycles):
                frame = sim.frame()
                res = pipe.step(frame, odom_pose=getattr(sim, "odom_pose", None))
                w0 = time.perf_counter()
                top = pipe.top_world()
                robot = res.robot_pose or frame.base_pose  # the pipeline's localization
                motion = ex.act(robot, res.behavior, top.objects if top else ())
                plan_s = time.perf_counter() - w0
                metrics.on_step(res)
                rec.cycles += 1
                tp = sim.true_pose
                traj.append((tp.translation[0], tp.translation[1], now_s()))
                if logger is not None:
                    logger.log_step(now_s(), frame, res, hypotheses=res.hypotheses, plan=motion.path, robot_pose=robot)
                    b = res.behavior
                    key = (b.type, b.target, b.goal and tuple(round(v, 1) for v in b.goal[:2]), motion.status) if b else None
                    if key != last_logged:
                        last_logged = key
                        if b is not None:
                            logger.log_text(now_s(), f"{motion.status}: {b.type}({b.target_class} {b.target}"
                                            f"{'?' if b.target_is_predicted else ''}) p={b.probability:.2f} goal "
                                            f"({b.goal[0]:.1f}, {b.goal[1]:.1f})")
                wait(res.timings_s.get("cycle", 0.0) + plan_s)
                advance(1, status=motion.status)
                if motion.status == "arrived" and res.behavior is not None and not _confirmed(res, frame, robot, pipe.best):
                    # At the goal of a seen target that this frame does not show: look again before the
                    # arm goes; after a few tries the place is discounted and the search goes on.
                    unconfirmed += 1
                    if unconfirmed >= CONFIRM_TRIES and pipe.best is not None:
                        pipe.mark_looked(pipe.best.target.position[:2], robot.translation[:2])
                        unconfirmed = 0
                        if logger is not None:
                            logger.log_text(now_s(), f"{pipe.best.target.class_name} at ({pipe.best.target.position[0]:.1f}, "
                                            f"{pipe.best.target.position[1]:.1f}) not confirmed from its goal", level="WARN")
                    motion = replace(motion, status="confirming",
                                     commands=motion.commands + tuple(ex.controller.turn(robot.yaw + _turned_by(motion), robot.yaw + _turned_by(motion) + LOOK_RAD[unconfirmed % 3])))
                elif motion.status == "arrived" and res.behavior is not None:
                    b = res.behavior
                    obj = pipe.best.target if pipe.best is not None else None
                    # where the mapped target truly is, with the odometry error of this frame (before moving)
                    mapped_true = _truth_of(sim, robot, obj) if obj is not None else None
                    for c in motion.commands:  # the final turn to face the target
                        sim.advance(c.v_mps, c.w_radps, c.dt_s)
                    arm = ARM_S.get(b.type, 0.0)
                    tp = sim.true_pose
                    truth = by_id.get(task.target)
                    reach_d = math.hypot(truth.position[0] - tp.translation[0], truth.position[1] - tp.translation[1]) if truth else 0.0
                    if arm > 0:
                        arm += max(0.0, reach_d - GRASP_DISTANCE_M) / APPROACH_SPEED_MPS
                    wait(arm)
                    rec.arm_s = arm
                    rec.chosen_target = b.target
                    ok = obj is not None and truth is not None and b.type == task.behavior
                    if obj is not None and truth is not None:
                        tx, ty = mapped_true
                        rec.error_m = math.hypot(tx - truth.position[0], ty - truth.position[1])
                        ok = ok and rec.error_m <= TARGET_TOLERANCE_M and obj.class_name == truth.class_name
                        if arm > 0:
                            dx, dy = truth.position[0] - tp.translation[0], truth.position[1] - tp.translation[1]
                            bearing = math.atan2(dy, dx) - tp.yaw
                            bearing = (bearing + math.pi) % (2 * math.pi) - math.pi
                            ok = ok and reach_d <= MAX_APPROACH_M and abs(bearing) < math.radians(45)
                    rec.success = bool(ok)
                    rec.time_s = now_s() - rec.start_s
                    if logger is not None:
                        logger.log_text(now_s(), f"task {k + 1} {'done' if ok else 'FAILED'}: {b.type} {b.target_class} "
                                        f"in {rec.time_s:.1f} s (target error {rec.error_m if rec.error_m is not None else float('nan'):.2f} m)",
                                        level="INFO" if ok else "WARN")
                    break
                if res.behavior is not None and ((motion.status == "looking" and ex.looks >= MAX_LOOKS) or motion.status == "blocked"):
                    cand = pipe.best
                    if cand is not None:
                        vp = robot.translation[:2] if motion.status == "looking" else res.behavior.goal[:2]
                        pipe.mark_looked(cand.target.position[:2], vp)
                        if logger is not None:
                            logger.log_text(now_s(), f"looked at {cand.target.class_name}? at ({cand.target.position[0]:.1f}, "
                                            f"{cand.target.position[1]:.1f}) for {ex.looks} cycles: not there", level="WARN")
                    ex.reset_target()
                for c in motion.commands:
                    sim.advance(c.v_mps, c.w_radps, c.dt_s)
                    metrics.motion_s += c.dt_s
                    metrics.distance_m += abs(c.v_mps) * c.dt_s
            else:
                rec.success = False  # ran out of cycles
                if logger is not None:
                    logger.log_text(now_s(), f"task {k + 1} FAILED: no target reached in {config.max_cycles} cycles", level="WARN")
    pipe.close()
    entry = {
        "mode": config.mode,
        "source": {"kind": "closed_loop", "world": world.name, "dataset": None},
        "config": config.to_dict(),
        "table1": metrics.table1(),
        "tasks": [t.to_dict() for t in metrics.tasks],
        "stages": pipe.timer.summary(),
        "counts": {"cycles": metrics.frames, "motion_s": metrics.motion_s, "distance_m": metrics.distance_m,
                   "behavior_worlds": metrics.behavior_worlds, "sim_time_s": now_s()},
        "detectors": [list(i.detectors) for i in pipe.instructions],
    }
    return ClosedLoopRun(config.mode, world.name, metrics, entry, traj)
