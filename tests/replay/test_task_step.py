"""The task rules after a step (``closed_loop.task_step``): a target is acted on only when two
viewpoints confirm it; one that a second viewpoint contradicts is given up."""

import math

import numpy as np

from toolkit.messages import Behavior, CameraIntrinsics, Frame, Observation3D, StepResult, WorldHypothesis, WorldObject
from toolkit.planning.executive import Executive, MotionStatus
from toolkit.planning.grid import OccupancyGrid
from toolkit.planning.policy import Candidate
from toolkit.replay import closed_loop as cl
from toolkit.replay.closed_loop import task_step
from toolkit.transforms import Transform

INTR = CameraIntrinsics(32, 24, 30.0, 30.0, 16.0, 12.0)
BALL = WorldObject("o1", "ball", (4.0, 4.0, 0.08), size=(0.15, 0.15, 0.15), existence=0.95, detections=5)


class Pipe:
    """What ``task_step`` needs of the pipeline: the chosen candidate, the top world, ``mark_looked``."""

    def __init__(self, target: WorldObject) -> None:
        b = Behavior("retrieve", target.id, target.class_name, 0.9, (2.5, 4.0, 0.0))
        self.best = Candidate(b, 0.9, target, (0,), 0.9)
        self.world = WorldHypothesis((target,), 1.0)
        self.looked: list[tuple] = []

    def top_world(self):
        return self.world

    def mark_looked(self, xy, viewpoint=None):
        self.looked.append((tuple(xy), viewpoint))


def frame_at(x: float, y: float, yaw: float) -> Frame:
    p = Transform.from_xy_yaw(x, y, yaw)
    return Frame(0, INTR, p, p, np.zeros((24, 32, 3), np.uint8), np.zeros((24, 32), np.float32))


def step(pipe, ex, robot: Transform, seen: bool, unconfirmed: int = 0):
    """One step at the goal: arrived, with (``seen``) or without a detection of the ball in the frame."""
    obs = (Observation3D("ball", 0.8, np.array(BALL.position), np.full(3, 0.15), np.eye(3) * 0.01, 0, 1.5,
                         np.zeros(3)),) if seen else ()
    b = pipe.best.behavior
    res = StepResult(0, "ap", ("ball",), (), obs, b, 1.0, {})
    motion = ex.act(robot, b, pipe.world.objects)
    return motion, task_step(pipe, ex, res, frame_at(robot.translation[0], robot.translation[1], robot.yaw), robot,
                             motion, unconfirmed)


def test_the_arm_waits_for_a_second_viewpoint_and_goes_when_it_confirms():
    ex = Executive(OccupancyGrid((0.0, 0.0, 8.0, 8.0), 0.1))
    pipe = Pipe(BALL)
    at_first = Transform.from_xy_yaw(2.5, 4.0, 0.0)
    motion, ts = step(pipe, ex, at_first, seen=True)
    assert motion.status is MotionStatus.ARRIVED and not ts.arm
    assert ts.motion.status is MotionStatus.CONFIRMING and ex.verification is not None
    goal = ex.verification.goal
    assert goal is not None and math.dist(goal[:2], (2.5, 4.0)) >= cl.VERIFY_BASELINE_M
    assert abs(math.dist(goal[:2], (4.0, 4.0)) - 1.5) < 1e-6
    # next cycle: the executive heads for the second viewpoint though the policy's goal is the first
    moving = ex.act(Transform.from_xy_yaw(2.5, 4.0, 0.2), pipe.best.behavior, pipe.world.objects)
    assert moving.status is MotionStatus.MOVING and moving.goal == goal
    there = Transform.from_xy_yaw(goal[0], goal[1], goal[2])
    ex._last = None  # teleported there: no stall
    motion, ts = step(pipe, ex, there, seen=True)
    assert motion.status is MotionStatus.ARRIVED and ts.arm
    assert ex.verification is None and pipe.looked == []


def test_a_target_the_second_viewpoint_does_not_show_is_given_up():
    ex = Executive(OccupancyGrid((0.0, 0.0, 8.0, 8.0), 0.1))
    pipe = Pipe(BALL)
    _, ts = step(pipe, ex, Transform.from_xy_yaw(2.5, 4.0, 0.0), seen=True)
    goal = ex.verification.goal
    there = Transform.from_xy_yaw(goal[0], goal[1], goal[2])
    unconfirmed = ts.unconfirmed
    for k in range(cl.CONFIRM_TRIES):
        ex._last = None
        _, ts = step(pipe, ex, there, seen=False, unconfirmed=unconfirmed)
        assert not ts.arm
        unconfirmed = ts.unconfirmed
    assert len(pipe.looked) == 1 and math.dist(pipe.looked[0][0], (4.0, 4.0)) < 1e-9  # the place is given up
    assert ex.verification is None
    assert any("not confirmed" in w for w in ts.warnings)


def test_a_target_without_a_reachable_second_viewpoint_is_acted_on_from_the_first():
    g = OccupancyGrid((0.0, 0.0, 8.0, 8.0), 0.1)
    g.logodds[:, :] = 3.5  # everything occupied except a corridor along y = 4 up to the ball
    g.logodds[38:43, :] = -2.0
    g._inflated = None
    ex = Executive(g)
    pipe = Pipe(BALL)
    motion, ts = step(pipe, ex, Transform.from_xy_yaw(2.5, 4.0, 0.0), seen=True)
    assert motion.status is MotionStatus.ARRIVED and ts.arm and ex.verification is None


def test_an_unconfirmed_first_arrival_looks_again_as_before():
    ex = Executive(OccupancyGrid((0.0, 0.0, 8.0, 8.0), 0.1))
    pipe = Pipe(BALL)
    _, ts = step(pipe, ex, Transform.from_xy_yaw(2.5, 4.0, 0.0), seen=False)
    assert not ts.arm and ts.unconfirmed == 1 and ts.motion.status is MotionStatus.CONFIRMING
    assert ex.verification is None


def test_confirmation_reads_the_observations_in_the_pose_they_were_lifted_in():
    """With scan matching the step lifts in the corrected pose (``StepResult.observed_from``), which can be
    metres from the source frame's drifted one: a detection on the target confirms it all the same."""
    ex = Executive(OccupancyGrid((0.0, 0.0, 8.0, 8.0), 0.1))
    pipe = Pipe(BALL)
    robot = Transform.from_xy_yaw(2.5, 4.0, 0.0)
    obs = (Observation3D("ball", 0.8, np.array(BALL.position), np.full(3, 0.15), np.eye(3) * 0.01, 0, 1.5, np.zeros(3)),)
    b = pipe.best.behavior
    drifted = frame_at(1.0, 2.5, 0.3)  # the source's believed pose, 2 m and 0.3 rad off
    motion = ex.act(robot, b, pipe.world.objects)
    assert motion.status is MotionStatus.ARRIVED
    lifted_in_matched = StepResult(0, "ap", ("ball",), (), obs, b, 1.0, {}, observed_from=robot)
    assert cl._confirmed(lifted_in_matched, drifted, robot, pipe.best)
    # the old reading (observations taken to be in the drifted frame's pose) puts the ball 2 m off
    lifted_in_drifted = StepResult(0, "ap", ("ball",), (), obs, b, 1.0, {})
    assert not cl._confirmed(lifted_in_drifted, drifted, robot, pipe.best)
