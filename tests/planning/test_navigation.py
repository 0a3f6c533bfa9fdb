"""Navigation failure classes of multi-room worlds: goals behind walls, no path, collisions, second looks."""

import math


from toolkit.messages import Behavior, WorldObject
from toolkit.planning import executive as exm
from toolkit.planning.executive import Executive, MotionStatus
from toolkit.planning.goals import goal_near, in_sight
from toolkit.planning.grid import L_MAX, OccupancyGrid
from toolkit.transforms import Transform


def wall_grid(door: bool = False) -> OccupancyGrid:
    """A 10 x 6 m grid with a lidar wall along x = 5 (a doorway at y 4.2-5.6 when ``door``)."""
    g = OccupancyGrid((0.0, 0.0, 10.0, 6.0), 0.1)
    for r in range(g.height):
        y = g.to_point((r, 0))[1]
        if door and 4.2 <= y <= 5.6:
            continue
        g.logodds[r, g.to_cell(5.0, y)[1]] = L_MAX
    g._inflated = None
    return g


def test_a_goal_next_to_a_target_behind_a_wall_is_on_the_targets_side():
    g = wall_grid(door=True)
    target = WorldObject("b1", "box", (4.2, 2.0, 0.15), size=(0.6, 0.5, 0.3))
    robot = (7.5, 2.0)  # the next room: the nearest spots on the circle are behind the wall
    gx, gy, gyaw = goal_near(target, robot, g)
    assert gx < 5.0, (gx, gy)
    assert in_sight(g, g.walls(), (gx, gy), (4.2, 2.0), 0.5)
    assert abs(math.atan2(2.0 - gy, 4.2 - gx) - gyaw) < 1e-9


def test_without_walls_the_nearest_spot_wins_as_before():
    g = OccupancyGrid((0.0, 0.0, 10.0, 6.0), 0.1)
    target = WorldObject("b1", "box", (4.2, 2.0, 0.15), size=(0.6, 0.5, 0.3))
    gx, gy, _ = goal_near(target, (7.5, 2.0), g)
    assert gx > 4.2 and abs(gy - 2.0) < 0.3  # on the robot's side, facing it


def test_in_sight_sees_past_the_targets_own_footprint_but_not_a_wall():
    g = wall_grid()
    walls = g.walls()
    assert not in_sight(g, walls, (6.5, 3.0), (4.0, 3.0), 0.5)
    assert in_sight(g, walls, (3.0, 3.0), (4.0, 3.0), 0.5)
    assert in_sight(g, walls, (6.5, 3.0), (5.2, 3.0), 0.5)  # the wall is within the target's margin


def pose(x, y, yaw=0.0):
    return Transform.from_xy_yaw(x, y, yaw)


def test_no_path_forgets_the_bumps_then_reports_blocked():
    g = OccupancyGrid((0.0, 0.0, 6.0, 6.0), 0.1)
    g.logodds[22:39, 7] = g.logodds[22:39, 23] = L_MAX  # walled in all round (x 0.7-2.3, y 2.2-3.8)
    g.logodds[22, 7:24] = g.logodds[38, 7:24] = L_MAX
    g._inflated = None
    ex = Executive(g)
    ex.bumps.extend([(1.0, 1.0), (1.2, 1.0)])
    b = Behavior("navigate", "b1", "box", 1.0, (4.5, 3.0, 0.0))
    statuses = [ex.act(pose(1.5, 3.0, k * math.pi / 4), b, ()).status for k in range(exm.NO_PATH_TO_GIVE_UP)]
    assert statuses[:-1] == [MotionStatus.NO_PATH] * (exm.NO_PATH_TO_GIVE_UP - 1)  # turning in place to see more
    assert statuses[-1] is MotionStatus.BLOCKED
    assert ex.bumps == []  # forgotten after NO_PATH_TO_FORGET cycles
    assert ex.act(pose(1.5, 3.0, math.pi), b, ()).status is MotionStatus.NO_PATH  # counting starts again


def test_a_forward_collision_marks_the_whole_front_and_backs_off_the_way_it_came():
    g = OccupancyGrid((0.0, 0.0, 6.0, 6.0), 0.1)
    ex = Executive(g)
    b = Behavior("navigate", "b1", "box", 1.0, (5.0, 1.0, 0.0))
    m = ex.act(pose(1.0, 1.0), b, ())
    assert m.status is MotionStatus.MOVING
    m = ex.act(pose(1.0, 1.0), b, ())  # odometry: it did not move
    assert m.status is MotionStatus.RECOVERING
    assert len(ex.bumps) == len(exm.BUMP_LATERAL_M)
    xs = {round(x, 2) for x, _ in ex.bumps}
    ys = sorted(round(y, 2) for _, y in ex.bumps)
    assert xs == {round(1.0 + exm.BUMP_AHEAD_M, 2)} and ys == [0.75, 1.0, 1.25]
    assert len(m.commands) == 1 and m.commands[0].v_mps < 0 and m.commands[0].w_radps == 0.0
    assert abs(abs(m.commands[0].v_mps) * m.commands[0].dt_s - exm.BACK_OFF_M) < 1e-9


def test_a_second_look_drives_to_another_side_of_the_target_until_the_behavior_changes():
    g = OccupancyGrid((0.0, 0.0, 8.0, 8.0), 0.1)
    ex = Executive(g)
    target = WorldObject("o1", "ball", (4.0, 4.0, 0.08), size=(0.15, 0.15, 0.15))
    v = ex.verify_target(pose(2.5, 4.0), target, [target])
    assert v.goal is not None
    r = math.dist(v.goal[:2], (4.0, 4.0))
    assert abs(r - 1.5) < 1e-6 and math.dist(v.goal[:2], (2.5, 4.0)) > 0.9
    assert abs(math.atan2(4.0 - v.goal[1], 4.0 - v.goal[0]) - v.goal[2]) < 1e-9
    b = Behavior("retrieve", "o1", "ball", 0.9, (2.5, 4.0, 0.0))
    m = ex.act(pose(2.5, 4.0), b, [target])
    assert m.status is MotionStatus.MOVING and m.goal == v.goal  # the verification viewpoint, not the policy's goal
    other = WorldObject("o2", "ball", (7.0, 7.0, 0.08))
    m = ex.act(pose(2.8, 4.0), Behavior("retrieve", "o2", "ball", 0.9, (6.0, 6.0, 0.0)), [target, other])  # it moved
    assert ex.verification is None and m.goal == (6.0, 6.0, 0.0)


def test_a_second_look_never_picks_a_viewpoint_behind_a_wall():
    g = wall_grid()
    ex = Executive(g)
    target = WorldObject("o1", "ball", (4.0, 3.0, 0.08), size=(0.15, 0.15, 0.15))
    v = ex.verify_target(pose(4.0, 1.5, math.pi / 2), target, [target])
    assert v.goal is not None and v.goal[0] < 5.0
    assert in_sight(g, g.walls(), v.goal[:2], (4.0, 3.0), 0.3)


def test_planning_keeps_clearance_where_there_is_room_and_squeezes_where_there_is_not():
    g = wall_grid(door=True)  # doorway 1.4 m wide
    ex = Executive(g)
    path = ex.plan((2.0, 4.9), (8.0, 4.9), radius_m=exm.CLEARANCE_M)
    assert path is not None
    mask = exm.planning_mask(g, (), (), exm.CLEARANCE_M)
    assert not mask[g.to_cell(5.0, 4.9)]
    narrow = OccupancyGrid((0.0, 0.0, 10.0, 6.0), 0.1)
    for r in range(narrow.height):
        y = narrow.to_point((r, 0))[1]
        if not 4.5 <= y <= 5.4:  # a 0.9 m gap: only the squeeze fits
            narrow.logodds[r, narrow.to_cell(5.0, y)[1]] = L_MAX
    ex2 = Executive(narrow)
    m = ex2.act(pose(2.0, 4.95), Behavior("navigate", "x", "box", 1.0, (8.0, 4.95, 0.0)), ())
    assert m.status is MotionStatus.MOVING
    assert ex2.plan((2.0, 4.95), (8.0, 4.95), radius_m=exm.CLEARANCE_M) is None
