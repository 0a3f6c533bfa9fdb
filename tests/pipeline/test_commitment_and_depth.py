"""The search that commits (planning.policy.Commitment) and the camera's obstacle layer (planning.depth):
the policy keeps a target through score jitter, leaves it for a clearly better one or once it lapses;
depth points mark a low object the lidar misses, and the executive drives around it instead of into it."""

import math

import numpy as np

from toolkit.messages import Behavior, WorldObject
from toolkit.planning.controller import Controller
from toolkit.planning.depth import depth_points
from toolkit.planning.executive import Executive, MotionStatus
from toolkit.planning.goals import goal_near
from toolkit.planning.grid import OccupancyGrid
from toolkit.planning.policy import HOLD_CYCLES, Candidate, Commitment, choose, choose_committed
from toolkit.sim.camera import camera_pose_from_base
from toolkit.sim.simulator import Simulator
from toolkit.sim.world import parse_world_text


def cand(cid, x, y, p, predicted=True):
    o = WorldObject(cid, "ball", (x, y, 0.3), is_predicted=predicted)
    return Candidate(Behavior("retrieve", cid, "ball", p), p, o, (0,))


def goal_of(o):
    return (o.position[0] - 1.0, o.position[1], 0.0)


def dist_from(robot):
    return lambda g: math.dist(robot, g[:2])


def test_the_plain_argmax_flips_with_jitter_the_committed_policy_does_not():
    robot = (0.0, 0.0)
    plain, kept = [], []
    c = Commitment()
    for k in range(10):
        jitter = 0.02 if k % 2 else -0.02  # two places of nearly equal probability, weights jittering
        cands = [cand("a", 4.0, 1.0, 0.5 + jitter), cand("b", 4.0, -1.0, 0.5 - jitter)]
        plain.append(choose(cands, robot, goal_of, dist_from(robot)).behavior.target)
        kept.append(choose_committed(cands, robot, goal_of, dist_from(robot), c).behavior.target)
    assert len(set(plain)) == 2  # flip-flops
    assert len(set(kept)) == 1 and c.switches == 0


def test_a_clearly_better_target_takes_over_and_lost_evidence_releases_the_commitment():
    robot = (0.0, 0.0)
    c = Commitment()
    assert choose_committed([cand("a", 4.0, 1.0, 0.5), cand("b", 4.0, -1.0, 0.45)], robot, goal_of, dist_from(robot), c).behavior.target == "a"
    # a seen ball (probability 0.9, score 1.8x): switch
    best = choose_committed([cand("a", 4.0, 1.0, 0.5), cand("b", 4.0, -1.0, 0.9, predicted=False)], robot, goal_of, dist_from(robot), c)
    assert best.behavior.target == "b" and c.switches == 1
    c2 = Commitment()
    seen = dict(predicted=False)
    choose_committed([cand("a", 4.0, 1.0, 0.5, **seen), cand("b", 4.0, -1.0, 0.45, **seen)], robot, goal_of, dist_from(robot), c2)
    # the kept seen object lost most of its probability (the map looked): the commitment lapses although
    # the challenger is not 1.5 times better
    best = choose_committed([cand("a", 4.0, 1.0, 0.2, **seen), cand("b", 4.0, -1.0, 0.25, **seen)], robot, goal_of, dist_from(robot), c2)
    assert best.behavior.target == "b" and c2.lapses == 1


def test_a_target_being_verified_is_held_against_a_better_challenger_and_while_the_candidates_miss_it():
    robot = (0.0, 0.0)
    seen = dict(predicted=False)
    free, held = Commitment(), Commitment()
    for c in (free, held):
        choose_committed([cand("a", 4.0, 1.0, 0.5, **seen)], robot, goal_of, dist_from(robot), c)
    held.hold = ("ball", 4.0, 1.0)  # the executive verifies the seen ball at (4, 1)
    challenger = [cand("a", 4.0, 1.0, 0.5, **seen), cand("b", 4.0, -1.0, 0.95)]  # scores 1.9x the kept one
    assert choose_committed(challenger, robot, goal_of, dist_from(robot), free).behavior.target == "b"
    assert choose_committed(challenger, robot, goal_of, dist_from(robot), held).behavior.target == "a"
    # the nearest-first ranking hides the kept ball from the candidates: the top world still has it
    top = [WorldObject("a", "ball", (4.0, 1.0, 0.3), existence=0.95, detections=5), challenger[1].target]
    picks = [choose_committed([challenger[1]], robot, goal_of, dist_from(robot), held, top).behavior.target
             for _ in range(HOLD_CYCLES + 1)]
    assert picks == ["a"] * HOLD_CYCLES + ["b"]  # held for HOLD_CYCLES cycles running, then let go
    assert held.absent == 0 and held.switches == 1
    # not being verified: a target missing from the candidates is not kept
    c = Commitment()
    choose_committed([cand("a", 4.0, 1.0, 0.5, **seen)], robot, goal_of, dist_from(robot), c)
    assert choose_committed([challenger[1]], robot, goal_of, dist_from(robot), c, top).behavior.target == "b"


def test_a_hypothesized_target_is_kept_through_particle_weight_swings_on_the_way_and_left_once_refuted():
    robot = (0.0, 0.0)  # 3.2 m from the goal of "a": on its way
    c = Commitment()
    # every particle drew its own new place (probability ~1/N each): the nearer one is taken
    first = choose_committed([cand("a", 4.0, 1.0, 0.06), cand("b", 6.0, -1.0, 0.05)], robot, goal_of, dist_from(robot), c)
    assert first.behavior.target == "a"
    # renormalized weights halve the kept one's probability: nothing was learned about its place, it stays
    best = choose_committed([cand("a", 4.0, 1.0, 0.025), cand("b", 6.0, -1.0, 0.06)], robot, goal_of, dist_from(robot), c)
    assert best.behavior.target == "a" and c.lapses == 0
    # a drop to a tenth (the place's hypothesis mostly refuted) still lapses
    best = choose_committed([cand("a", 4.0, 1.0, 0.006), cand("b", 6.0, -1.0, 0.06)], robot, goal_of, dist_from(robot), c)
    assert best.behavior.target == "b" and c.lapses == 1
    # at the goal what the robot sees is evidence: half the probability gone lapses as for a seen target
    at_goal = (2.5, 1.0)
    c2 = Commitment()
    choose_committed([cand("a", 4.0, 1.0, 0.06), cand("b", 6.0, -1.0, 0.05)], at_goal, goal_of, dist_from(at_goal), c2)
    best = choose_committed([cand("a", 4.0, 1.0, 0.025), cand("b", 6.0, -1.0, 0.06)], at_goal, goal_of, dist_from(at_goal), c2)
    assert c2.lapses == 1


def test_the_goal_next_to_a_kept_target_does_not_jump_sides():
    g = OccupancyGrid((0.0, 0.0, 10.0, 10.0), 0.1)
    target = WorldObject("box", "box", (5.0, 5.0, 0.15), (0.6, 0.5, 0.3))
    first = goal_near(target, (2.0, 5.2), g)
    assert first[0] < 5.0  # the side facing the robot
    # the robot has swung round a little (a detour): without keep the goal jumps to the nearer side
    moved = (3.8, 6.8)
    assert math.dist(goal_near(target, moved, g)[:2], first[:2]) > 1.0
    kept = goal_near(target, moved, g, keep=first[:2])
    assert math.dist(kept[:2], first[:2]) < 1e-9
    # far round the other side the kept goal is too long a way: the nearer side wins again
    assert math.dist(goal_near(target, (6.5, 7.5), g, keep=first[:2])[:2], first[:2]) > 1.0


LOW_CAN_WORLD = """
format: aptk-world/1
name: low-can
environment: indoor
bounds: {min: [0, 0], max: [8, 4]}
robot_start: {x: 1.0, y: 2.0, yaw: 0.0}
obstacles: []
objects:
  - {id: book_1, class: book, pose: {x: 3.2, y: 2.0, yaw: 0.0}}
"""


def _drive(use_depth: bool):
    world = parse_world_text(LOW_CAN_WORLD, "low-can.yaml")
    sim = Simulator(world, seed=0, noise=False)
    grid = OccupancyGrid(world.bounds, 0.1)
    ex = Executive(grid, Controller(max_step_m=0.3))
    goal = Behavior("navigate", "x", "cone", 1.0, goal=(6.0, 2.0, 0.0))
    collided = False
    for _ in range(60):
        f = sim.frame()
        grid.update_scan(f.scan, sim.true_pose)
        if use_depth:
            pts = depth_points(f.depth, f.intrinsics, camera_pose_from_base(sim.true_pose))
            grid.update_depth(pts.obstacles, pts.floor)
        m = ex.act(sim.true_pose, goal)
        if m.status is MotionStatus.ARRIVED:
            break
        for c in m.commands:
            collided |= not sim.advance(c.v_mps, c.w_radps, c.dt_s)
    return grid, sim, ex, collided, m.status


def test_the_depth_layer_marks_a_book_below_the_lidar_and_the_robot_drives_round_it():
    grid, sim, ex, collided, status = _drive(use_depth=True)
    assert grid.occupied()[grid.to_cell(3.2, 2.0)]  # a 4 cm book: only the camera sees it
    assert not collided and not ex.bumps and status is MotionStatus.ARRIVED
    # without the layer the lidar passes over the book and the robot runs into it
    grid, sim, ex, collided, status = _drive(use_depth=False)
    assert not grid.occupied()[grid.to_cell(3.2, 2.0)]
    assert collided or ex.bumps


def test_depth_points_split_floor_from_obstacles():
    world = parse_world_text(LOW_CAN_WORLD, "low-can.yaml")
    sim = Simulator(world, seed=0, noise=False)
    f = sim.frame()
    pts = depth_points(f.depth, f.intrinsics, camera_pose_from_base(sim.true_pose))
    assert len(pts.floor) > 1000 and len(pts.obstacles) > 3
    near_book = np.hypot(pts.obstacles[:, 0] - 3.2, pts.obstacles[:, 1] - 2.0) < 0.3
    assert near_book.all()  # nothing else in this world stands on the floor within 3 m
