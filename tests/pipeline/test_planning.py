"""Planning: occupancy grid from lidar, A*, speed-limited controller, goals, policy, executive."""

import math

import numpy as np

from toolkit.messages import Behavior, LaserScan, WorldHypothesis, WorldObject
from toolkit.planning.astar import astar, nearest_free, smooth
from toolkit.planning.controller import HUSKY_MAX_V, HUSKY_MAX_W, Controller
from toolkit.planning.executive import Executive
from toolkit.planning.goals import goal_near
from toolkit.planning.grid import OccupancyGrid
from toolkit.planning.policy import aggregate, choose, psi
from toolkit.transforms import Transform


def wall_scan(wall_x: float, robot_x: float = 0.0) -> LaserScan:
    """A 270-degree scan from (robot_x, 0) facing +x in front of a wall at x = wall_x (nothing elsewhere)."""
    angles = -math.radians(135) + math.radians(0.25) * np.arange(1081)
    ranges = np.full(angles.shape, np.inf, dtype=np.float32)
    front = np.cos(angles) > 0.05
    ranges[front] = ((wall_x - robot_x) / np.cos(angles[front])).astype(np.float32)
    ranges[ranges > 30] = np.inf
    return LaserScan(0, float(angles[0]), math.radians(0.25), 0.1, 30.0, ranges)


def test_grid_marks_wall_occupied_and_the_way_there_free():
    g = OccupancyGrid((-1.0, -4.0, 5.0, 4.0), 0.1)
    for _ in range(3):
        g.update_scan(wall_scan(3.0), Transform.from_xy_yaw(0.0, 0.0, 0.0))
    assert g.occupied()[g.to_cell(3.02, 0.0)]
    assert g.occupied()[g.to_cell(3.02, 1.5)]
    assert g.known_free()[g.to_cell(1.5, 0.0)]
    assert not g.occupied()[g.to_cell(1.5, 0.0)]
    assert not g.is_free(2.8, 0.0)  # inside the inflation margin
    assert g.is_free(1.5, 0.0)
    assert not g.known_free()[g.to_cell(-0.8, 0.0)]  # behind the robot, outside the 270-degree fan: unknown


def test_grid_uses_the_robot_pose():
    g = OccupancyGrid((-5.0, -5.0, 5.0, 5.0), 0.1)
    # Robot at (0, 0) facing +y: a "wall at 2 m ahead" lies at y = 2.
    g.update_scan(wall_scan(2.0), Transform.from_xy_yaw(0.0, 0.0, math.pi / 2))
    assert g.occupied()[g.to_cell(0.0, 2.02)]
    assert not g.occupied()[g.to_cell(2.02, 0.0)]


def test_astar_goes_around_a_wall_and_fails_when_enclosed():
    blocked = np.zeros((20, 20), dtype=bool)
    blocked[2:18, 10] = True
    path = astar(blocked, (10, 2), (10, 17))
    assert path is not None and path[0] == (10, 2) and path[-1] == (10, 17)
    assert not any(blocked[c] for c in path)
    assert any(r < 2 or r >= 18 for r, c in path if c == 10)  # went around an end
    length = sum(math.dist(a, b) for a, b in zip(path, path[1:]))
    assert length < 30
    sm = smooth(blocked, path)
    assert sm[0] == path[0] and sm[-1] == path[-1] and len(sm) < len(path)
    enclosed = blocked.copy()
    enclosed[5, 12:19] = enclosed[15, 12:19] = True
    enclosed[5:16, 12] = enclosed[5:16, 18] = True
    assert astar(enclosed, (10, 2), (10, 15)) is None
    assert nearest_free(blocked, (10, 10)) in {(10, 9), (10, 11)}


def test_controller_respects_the_step_and_speed_limits():
    c = Controller(max_step_m=0.3, v_mps=5.0, w_radps=9.0)
    assert c.v_mps <= HUSKY_MAX_V and c.w_radps <= HUSKY_MAX_W
    cmds, end, arrived = c.follow((0.0, 0.0, 0.0), [(0.0, 2.0)])
    assert not arrived
    assert math.isclose(math.hypot(end[0], end[1]), 0.3, abs_tol=1e-6)
    assert cmds[0].v_mps == 0 and cmds[0].w_radps > 0  # turn to face +y first
    assert all(abs(k.v_mps) <= HUSKY_MAX_V and abs(k.w_radps) <= HUSKY_MAX_W for k in cmds)
    dist = sum(k.v_mps * k.dt_s for k in cmds)
    assert math.isclose(dist, 0.3, abs_tol=1e-6)
    cmds, end, arrived = c.follow((0.0, 0.0, 0.0), [(0.2, 0.0)], goal_yaw=math.pi)
    assert arrived and math.isclose(end[2], math.pi)


def obj(i, cls, x, y, predicted=False, size=(0.3, 0.3, 0.3)):
    return WorldObject(i, cls, (x, y, 0.15), size, 0.0, predicted)


def test_goal_is_free_near_the_target_and_faces_it():
    g = OccupancyGrid((-5.0, -5.0, 5.0, 5.0), 0.1)
    g.update_scan(wall_scan(3.0), Transform.from_xy_yaw(0.0, 0.0, 0.0))
    target = obj("b", "box", 2.5, 0.0)
    gx, gy, gyaw = goal_near(target, (0.0, 0.0), g)
    assert g.is_free(gx, gy)
    assert 0.6 < math.hypot(gx - 2.5, gy) < 2.0
    assert gx < 2.5  # on the robot's side, not behind the wall
    assert abs(math.atan2(0.0 - gy, 2.5 - gx) - gyaw) < 1e-9


def test_policy_merges_particles_and_trades_probability_for_distance():
    near = obj("o1", "box", 1.0, 0.0)
    far = obj("o2", "box", 8.0, 0.0)
    w1 = WorldHypothesis((near, far), weight=0.5, particle=0)
    w2 = WorldHypothesis((obj("p7", "box", 1.1, 0.1), far), weight=0.5, particle=1)
    per_world = [
        (w1, [Behavior("retrieve", "o2", "box", 0.7), Behavior("retrieve", "o1", "box", 0.3)]),
        (w2, [Behavior("retrieve", "o2", "box", 0.7), Behavior("retrieve", "p7", "box", 0.3)]),
    ]
    cands = aggregate(per_world)
    assert len(cands) == 2
    assert math.isclose(cands[0].probability, 0.7) and cands[0].target.id == "o2"
    assert math.isclose(cands[1].probability, 0.3) and set(cands[1].particles) == {0, 1}
    best = choose(cands, (0.0, 0.0), lambda o: (o.position[0] - 0.5, o.position[1], 0.0))
    assert best.target.id == "o1"  # psi(0.5) * 0.3 beats psi(7.5) * 0.7
    assert math.isclose(best.score, psi(0.5) * 0.3)
    assert best.behavior.goal == (0.5, 0.0, 0.0) and math.isclose(best.behavior.probability, 0.3)
    best = choose(cands, (7.0, 0.0), lambda o: (o.position[0] - 0.5, o.position[1], 0.0))
    assert best.target.id == "o2"


def test_executive_moves_then_looks_at_a_hypothesis_and_arrives_at_a_seen_target():
    g = OccupancyGrid((-5.0, -5.0, 5.0, 5.0), 0.1)
    ex = Executive(g, Controller(max_step_m=0.3))
    b = Behavior("retrieve", "p1", "ball", 0.9, goal=(2.0, 0.0, 0.0), target_is_predicted=True)
    m = ex.act(Transform.from_xy_yaw(0.0, 0.0, 0.0), b)
    assert m.status == "moving"
    assert math.isclose(sum(c.v_mps * c.dt_s for c in m.commands), 0.3, abs_tol=1e-6)
    m = ex.act(Transform.from_xy_yaw(1.9, 0.0, 0.0), b)
    assert m.status == "looking"
    seen = Behavior("retrieve", "o1", "ball", 0.9, goal=(2.0, 0.0, 0.0), target_is_predicted=False)
    assert ex.act(Transform.from_xy_yaw(1.9, 0.0, 0.0), seen).status == "arrived"
    assert ex.act(Transform.from_xy_yaw(1.9, 0.0, 0.0), None).status == "exploring"


def test_executive_plans_around_mapped_objects_and_recovers_from_a_stall():
    g = OccupancyGrid((-5.0, -5.0, 5.0, 5.0), 0.1)
    ex = Executive(g, Controller(max_step_m=0.3))
    blocker = obj("t", "table", 1.5, 0.0, size=(1.0, 1.0, 0.7))
    path = ex.plan((0.0, 0.0), (3.0, 0.0), [blocker])
    assert path is not None and path[-1] == (3.0, 0.0)
    assert any(abs(p[1]) > 0.9 for p in path)  # detours around the table
    b = Behavior("navigate", "x", "box", 1.0, goal=(3.0, 0.0, 0.0))
    pose = Transform.from_xy_yaw(0.0, 0.0, 0.0)
    statuses = [ex.act(pose, b).status for _ in range(4)]  # the robot never moves
    assert "recovering" in statuses


def test_path_distances_go_around_walls_and_the_mask_frees_the_robot_spot():
    from toolkit.planning.astar import path_distances
    from toolkit.planning.executive import planning_mask

    blocked = np.zeros((30, 30), dtype=bool)
    blocked[5:25, 15] = True
    d = path_distances(blocked, (15, 2))
    assert d[15, 2] == 0 and d[15, 14] == 12
    assert d[15, 16] > 20  # around an end of the wall
    closed = blocked.copy()
    closed[5, 15:] = closed[24, 15:] = True
    closed[5:25, 29] = True
    assert d[15, 20] > 0 and path_distances(closed, (15, 2))[15, 20] == -1
    g = OccupancyGrid((-3.0, -3.0, 3.0, 3.0), 0.1)
    box = WorldObject("b", "box", (0.3, 0.0, 0.15), (0.5, 0.4, 0.3))
    m = planning_mask(g, [box], bumps=[(-1.5, -1.5)])
    assert m[g.to_cell(0.0, 0.0)] and m[g.to_cell(-1.5, -1.5)] and not m[g.to_cell(-1.5, 1.5)]
    m = planning_mask(g, [box], free_at=(0.0, 0.0))
    assert not m[g.to_cell(0.0, 0.0)]  # the robot stands there: it may plan its way out


def test_goal_goes_round_the_target_when_every_stand_off_was_tried():
    """Every reachable stand-off already tried (all within the avoid radius of a tried viewpoint): the goal is
    the tried spot farthest from all tried ones, not the spot the robot stands on (it stood there for good)."""
    from toolkit.planning.goals import AVOID_RADIUS_M, CANDIDATES, ViewGeometry, goal_radius

    g = OccupancyGrid((-5.0, -5.0, 5.0, 5.0), 0.1)
    target = obj("b", "box", 0.0, 0.0)
    rad = goal_radius(target, ViewGeometry())
    # tried: every spot on the stand-off circles, densely, except none; the last try stood where the robot is
    ring = [(s * rad * math.cos(a), s * rad * math.sin(a)) for s in (1.0, 1.2, 1.45)
            for a in np.linspace(0, 2 * math.pi, 4 * CANDIDATES, endpoint=False)]
    robot = (rad, 0.0)
    tried = ring[::3] + [robot]
    assert all(min(math.dist(p, t) for t in tried) < AVOID_RADIUS_M for p in ring)
    gx, gy, _ = goal_near(target, robot, g, avoid=tried)
    assert math.dist((gx, gy), robot) > AVOID_RADIUS_M  # it moves, round the target
    gap = min(math.dist((gx, gy), t) for t in tried)
    assert gap > 0.05  # and to a spot between the tried ones, not onto one
    # with spots left untried, those win as before
    gx2, gy2, _ = goal_near(target, robot, g, avoid=[robot])
    assert min(math.dist((gx2, gy2), t) for t in [robot]) >= AVOID_RADIUS_M
