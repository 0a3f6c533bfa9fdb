"""The body among clutter (planning.footprint, Executive._guard): the planner keeps the centre 0.45 m
from obstacles, but turning in place the Husky's corners sweep 0.6 m. A turn that would hit a known low
object goes the other way round, or after backing off; a turn that stalled on something the map does not
show is not tried the same way again from there."""

import math

from toolkit.messages import Behavior
from toolkit.planning.executive import Executive, MotionStatus
from toolkit.planning.footprint import BodyCheck
from toolkit.planning.grid import L_MAX, OccupancyGrid
from toolkit.sim.simulator import Simulator
from toolkit.sim.world import parse_world_text
from toolkit.transforms import Transform

CAN_BESIDE_WORLD = """
format: aptk-world/1
name: can-beside
environment: indoor
bounds: {min: [0, 0], max: [5, 5]}
robot_start: {x: 2.0, y: 2.0, yaw: 0.0}
obstacles: []
objects:
  - {id: can_1, class: can, pose: {x: 2.57, y: 2.22, yaw: 0.0}}
"""


def can_grid() -> OccupancyGrid:
    """The grid as the depth camera left it: the can's cell occupied (it is below the lidar's plane)."""
    g = OccupancyGrid((0.0, 0.0, 5.0, 5.0), 0.1)
    g.depth_logodds[g.to_cell(2.57, 2.22)] = L_MAX
    g._inflated = None
    return g


def test_the_body_check_sees_a_corner_sweep_that_the_planning_radius_misses():
    g = can_grid()
    check = BodyCheck(g, (2.0, 2.0, 0.0))
    assert not check.hits(2.0, 2.0, 0.0)  # it stands clear of the can
    assert math.dist((2.0, 2.0), (2.57, 2.22)) > 0.45 + 0.1  # and the planner's centre margin is kept
    assert not check.turn_free(2.0, 2.0, 0.0, math.pi / 2)  # but a quarter turn left sweeps the front-right corner into it
    assert not check.turn_free(2.0, 2.0, 0.0, -math.pi / 2)  # and one right the front-left corner
    assert check.turn_free(2.0, 2.0, 0.0, math.radians(5))  # a few degrees are free
    assert abs(check.free_run(2.0, 2.0, 0.0, -0.3) + 0.3) < 1e-9  # backing off is free,
    assert check.turn_free(1.7, 2.0, 0.0, math.pi / 2)  # and from 0.3 m back the turn is
    assert abs(check.free_run(2.0, 2.0, 0.0, 0.5)) < 0.1  # driving on, the front reaches the can at once


def _drive(guarded: bool):
    world = parse_world_text(CAN_BESIDE_WORLD, "can-beside.yaml")
    sim = Simulator(world, seed=0, noise=False)
    g = can_grid()
    ex = Executive(g)
    if not guarded:
        ex._guard = lambda pose, commands: tuple(commands)  # the executive before the body check
    goal = Behavior("navigate", "x", "cone", 1.0, goal=(2.0, 4.0, math.pi / 2))
    collided, status = False, None
    for _ in range(40):
        m = ex.act(sim.true_pose, goal)
        status = m.status
        if status is MotionStatus.ARRIVED:
            break
        for c in m.commands:
            if not sim.advance(c.v_mps, c.w_radps, c.dt_s):
                collided = True
                break
    return collided, status, ex


def test_a_turn_toward_a_known_can_goes_the_other_way_or_backs_off_first_and_the_robot_arrives():
    collided, status, ex = _drive(guarded=True)
    assert not collided and status is MotionStatus.ARRIVED and not ex.bumps
    # without the body check the same goal turns its corner into the can
    collided, _, _ = _drive(guarded=False)
    assert collided


def pose(x, y, yaw=0.0):
    return Transform.from_xy_yaw(x, y, yaw)


def test_a_turn_that_stalled_on_something_unmapped_is_not_tried_the_same_way_again():
    ex = Executive(OccupancyGrid((0.0, 0.0, 6.0, 6.0), 0.1))  # nothing mapped: the map cannot explain the stall
    b = Behavior("navigate", "b1", "box", 1.0, (3.0, 5.0, math.pi / 2))
    m = ex.act(pose(3.0, 3.0), b, ())
    assert m.status is MotionStatus.MOVING and m.commands[0].v_mps == 0.0 and m.commands[0].w_radps > 0  # left first
    m = ex.act(pose(3.0, 3.0), b, ())  # odometry: the turn did not happen, nor anything after it
    assert m.status is MotionStatus.RECOVERING
    assert ex.bumps == [] and len(ex.turn_blocks) == 1  # nothing ahead was hit: no marks in front
    m = ex.act(pose(3.0, 3.0), b, ())  # the escape was blocked too: still there
    assert m.status is MotionStatus.MOVING
    lead = m.commands[0]
    assert lead.v_mps == 0.0 and lead.w_radps < 0  # the long way round, not the stalled turn again
    ex.act(pose(3.0, 3.6, math.pi / 2), b, ())  # once it has moved away, the memory is dropped
    assert ex.turn_blocks == []
