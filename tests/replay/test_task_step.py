"""The task rules after a step (``closed_loop.task_step``): a target is acted on only when two
viewpoints confirm it; one that a second viewpoint contradicts is given up."""

import math
from dataclasses import replace

import numpy as np

from toolkit.messages import Behavior, CameraIntrinsics, Frame, Observation3D, StepResult, WorldHypothesis, WorldObject
from toolkit.pipeline.policies import GoalPolicy
from toolkit.planning.executive import VERIFY_MAX_RADIUS_M, Executive, MotionStatus
from toolkit.planning.grid import OccupancyGrid
from toolkit.planning.policy import Candidate
from toolkit.replay import closed_loop as cl
from toolkit.replay.closed_loop import task_step
from toolkit.transforms import Transform

INTR = CameraIntrinsics(32, 24, 30.0, 30.0, 16.0, 12.0)
BALL = WorldObject("o1", "ball", (4.0, 4.0, 0.08), size=(0.15, 0.15, 0.15), existence=0.95, detections=5)


class Pipe:
    """What ``task_step`` needs of the pipeline: the chosen candidate, the top world, ``mark_looked``,
    ``verifying`` (the target being verified, as the pipeline was last told it)."""

    def __init__(self, target: WorldObject) -> None:
        b = Behavior("retrieve", target.id, target.class_name, 0.9, (2.5, 4.0, 0.0))
        self.best = Candidate(b, 0.9, target, (0,), 0.9)
        self.world = WorldHypothesis((target,), 1.0)
        self.looked: list[tuple] = []
        self.verified: tuple | None = None

    def verifying(self, target):
        self.verified = (target[0], tuple(target[1:])) if target is not None else None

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
    assert pipe.verified == ("ball", (4.0, 4.0))  # the policy holds the ball while it is verified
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
    assert ex.verification is None and pipe.looked == [] and pipe.verified is None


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
    assert ex.verification is None and pipe.verified is None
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


class PolicyPipe(Pipe):
    """``Pipe`` with the real policy's bookkeeping of tried viewpoints behind ``look_from_another_side``."""

    def __init__(self, target: WorldObject, others: tuple[WorldObject, ...] = ()) -> None:
        super().__init__(target)
        b = replace(self.best.behavior, target_is_predicted=True)
        self.best = replace(self.best, behavior=b)
        self.world = WorldHypothesis((target, *others), 1.0)
        self.policy = GoalPolicy(OccupancyGrid((0.0, 0.0, 8.0, 8.0), 0.1))

    def mark_looked(self, xy, viewpoint=None):
        super().mark_looked(xy, viewpoint)
        self.policy.mark_looked(xy, viewpoint)

    def look_from_another_side(self, xy, viewpoint):
        return self.policy.another_side(xy, viewpoint)


def look_until_given_up(pipe, ex, robot: Transform):
    """Steps at ``robot``, the goal for the hypothesized target, nothing seen, until the look ends."""
    b = replace(pipe.best.behavior, goal=(robot.translation[0], robot.translation[1], robot.yaw))
    pipe.best = replace(pipe.best, behavior=b)
    res = StepResult(0, "ap", ("ball",), (), (), b, 1.0, {})
    for _ in range(cl.MAX_LOOKS + 1):
        ex._last = None  # it turns in place: no stall
        motion = ex.act(robot, b, pipe.world.objects)
        assert motion.status is MotionStatus.LOOKING
        ts = task_step(pipe, ex, res, frame_at(robot.translation[0], robot.translation[1], robot.yaw), robot, motion, 0)
        if ts.warnings:
            return ts
    raise AssertionError("the look never ended")


HYP_BALL = WorldObject("hyp2", "ball", (4.0, 4.0, 0.08), size=(0.12, 0.12, 0.12), is_predicted=True, existence=0.5)
SEEN_BOX = WorldObject("o3", "box", (4.05, 3.95, 0.17), size=(0.6, 0.5, 0.34), existence=0.9, detections=6)


def test_a_hypothesis_in_a_seen_box_is_looked_at_from_another_side_before_its_place_is_given_up():
    """The walls of a box hide its floor from some stand-offs: the first fruitless look only makes the
    policy avoid that viewpoint for the place; the second gives the place up."""
    ex = Executive(OccupancyGrid((0.0, 0.0, 8.0, 8.0), 0.1))
    pipe = PolicyPipe(HYP_BALL, (SEEN_BOX,))
    first = Transform.from_xy_yaw(2.5, 4.0, 0.0)
    ts = look_until_given_up(pipe, ex, first)
    assert pipe.looked == [] and any("another side" in w for w in ts.warnings)
    assert pipe.policy._tried(HYP_BALL.position) == [(2.5, 4.0)]  # goals for the place now avoid the first stand-off
    ts = look_until_given_up(pipe, ex, Transform.from_xy_yaw(4.0, 2.5, math.pi / 2))
    assert len(pipe.looked) == 1 and math.dist(pipe.looked[0][0], (4.0, 4.0)) < 1e-9
    assert any("not there" in w for w in ts.warnings)


def test_a_hypothesis_in_open_space_is_given_up_after_one_look():
    ex = Executive(OccupancyGrid((0.0, 0.0, 8.0, 8.0), 0.1))
    far_box = replace(SEEN_BOX, position=(6.5, 6.5, 0.17))  # a seen box, but not where the hypothesis is
    pipe = PolicyPipe(HYP_BALL, (far_box,))
    ts = look_until_given_up(pipe, ex, Transform.from_xy_yaw(2.5, 4.0, 0.0))
    assert len(pipe.looked) == 1 and any("not there" in w for w in ts.warnings)


def test_in_seen_container_needs_a_seen_container_around_the_target():
    assert cl.in_seen_container(HYP_BALL, (SEEN_BOX,))
    assert not cl.in_seen_container(HYP_BALL, (replace(SEEN_BOX, is_predicted=True),))  # a hypothesized box
    assert not cl.in_seen_container(HYP_BALL, (replace(SEEN_BOX, class_name="chair"),))  # not a container
    assert not cl.in_seen_container(HYP_BALL, (replace(SEEN_BOX, position=(4.5, 4.0, 0.17)),))  # 0.5 m off: beside it


def test_the_second_viewpoint_is_no_farther_than_the_arm_can_go_from():
    """The arm goes from the second viewpoint: a first confirmation from 2.4 m does not put it 2.4 m
    away too (with a little drift the grasp, limited to 2.5 m, would fall short)."""
    ex = Executive(OccupancyGrid((0.0, 0.0, 8.0, 8.0), 0.1))
    v = ex.verify_target(Transform.from_xy_yaw(1.6, 4.0, 0.0), BALL)
    assert v.goal is not None
    assert abs(math.dist(v.goal[:2], BALL.position[:2]) - VERIFY_MAX_RADIUS_M) < 1e-6
    near = ex.verify_target(Transform.from_xy_yaw(2.6, 4.0, 0.0), BALL)  # nearer than that: the same distance
    assert near.goal is not None and abs(math.dist(near.goal[:2], BALL.position[:2]) - 1.4) < 1e-6
