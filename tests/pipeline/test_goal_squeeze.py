"""Goals behind a doorway narrower than the full planning margin: chosen where the executive squeezes."""

import math

from toolkit.messages import Behavior, WorldHypothesis, WorldObject
from toolkit.pipeline.policies import GoalPolicy
from toolkit.planning.executive import HALF_WIDTH_M, Executive, planning_mask
from toolkit.planning.astar import path_distances
from toolkit.planning.goals import in_sight
from toolkit.planning.grid import ROBOT_RADIUS_M, OccupancyGrid
from toolkit.transforms import Transform


def _two_rooms(door_m: float) -> OccupancyGrid:
    """10 x 6 m, a wall at x = 5 with a doorway of ``door_m`` centred at y = 3 (lidar cells)."""
    g = OccupancyGrid((0.0, 0.0, 10.0, 6.0), 0.1)
    lo, hi = 3.0 - door_m / 2, 3.0 + door_m / 2
    g.mark_occupied_box(5.0, lo / 2, 0.1, lo)
    g.mark_occupied_box(5.0, (hi + 6.0) / 2, 0.1, 6.0 - hi)
    return g


def _choose(grid: OccupancyGrid, robot_xy, target_xy):
    ball = WorldObject("obj1", "ball", (target_xy[0], target_xy[1], 0.06))
    world = WorldHypothesis((ball,), weight=1.0, robot_pose=Transform.from_xy_yaw(*robot_xy, 0.0), particle=0)
    per_world = [(world, [Behavior("retrieve", "obj1", "ball", 1.0)])]
    policy = GoalPolicy(grid)
    _, best = policy.choose(per_world, world.robot_pose, world)
    return best


def test_a_doorway_only_the_squeeze_passes_still_gets_a_goal_on_the_far_side():
    grid = _two_rooms(0.9)  # 0.9 m: closed at the 0.45-m margin, open at the body's half width
    start = grid.to_cell(8.0, 3.0)
    assert path_distances(planning_mask(grid, free_at=(8.0, 3.0)), start)[grid.to_cell(2.0, 3.0)] < 0
    tight = planning_mask(grid, radius_m=HALF_WIDTH_M, free_at=(8.0, 3.0))
    assert path_distances(tight, start)[grid.to_cell(2.0, 3.0)] >= 0
    # the target 1 m behind the wall, out of sight through the doorway from the robot's side
    best = _choose(grid, (8.0, 3.0), (4.0, 1.0))
    gx, gy, _ = best.behavior.goal
    assert gx < 5.0 and in_sight(grid, grid.walls(), (gx, gy), (4.0, 1.0), 0.4)  # not through the wall
    path = Executive(grid).plan((8.0, 3.0), (gx, gy), radius_m=HALF_WIDTH_M)
    assert path is not None and math.dist(path[-1], (gx, gy)) < 0.2  # the executive gets there


def test_a_wide_doorway_is_planned_at_the_full_margin():
    grid = _two_rooms(2.0)
    assert ROBOT_RADIUS_M > HALF_WIDTH_M
    best = _choose(grid, (8.0, 3.0), (2.0, 3.0))
    gx, gy, _ = best.behavior.goal
    reach = path_distances(planning_mask(grid, free_at=(8.0, 3.0)), grid.to_cell(8.0, 3.0))
    assert gx < 5.0 and reach[grid.to_cell(gx, gy)] >= 0


def test_bump_marks_across_a_doorway_do_not_shut_the_room_behind_it():
    grid = _two_rooms(1.2)
    bumps = [(5.0, 3.0 + dy) for dy in (-0.5, -0.25, 0.0, 0.25, 0.5)]  # it scraped the door frame
    ball = WorldObject("obj1", "ball", (4.0, 1.0, 0.06))
    robot = Transform.from_xy_yaw(8.0, 3.0, 0.0)
    world = WorldHypothesis((ball,), weight=1.0, robot_pose=robot, particle=0)
    policy = GoalPolicy(grid, bumps=bumps)
    _, best = policy.choose([(world, [Behavior("retrieve", "obj1", "ball", 1.0)])], robot, world)
    gx, gy, _ = best.behavior.goal
    assert gx < 5.0 and in_sight(grid, grid.walls(), (gx, gy), (4.0, 1.0), 0.4)
    assert len(bumps) == 5  # the policy only looked past them; the executive forgets them when no path is left
