"""The executive: from the chosen behavior's goal to velocity commands for one perception cycle.

It plans with A* on the lidar occupancy grid (plus the footprints of mapped objects, which sit below
the lidar plane), follows the path with the speed-limited controller and reports what happened:

- ``moving``: on the way to the goal;
- ``looking``: at the goal of a hypothesized target; it turns to face where the target should be and
  sweeps a little, so the next map update confirms or refutes the hypothesis;
- ``arrived``: at the goal of a seen target (the task can end there);
- ``exploring``: no behavior to pursue; it turns in place to see more;
- ``blocked``: it bumped into unseen things ``STALLS_TO_GIVE_UP`` times on the way to this goal and is
  not within ``NEAR_ENOUGH_M`` of it (within, it counts as at the goal): the caller should have the
  pipeline pick another viewpoint (``Pipeline.mark_looked``);
- ``recovering``: it commanded motion but odometry shows it did not move or turn (or it has been
  ``moving`` for ``PROGRESS_WINDOW`` cycles without ``MIN_PROGRESS_M`` of headway) (a collision with
  something the lidar and the detectors do not see, e.g. a can on the floor): it marks a small obstacle
  where the front of the robot was heading, backs off and turns, and plans around the mark from then on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Iterable

import numpy as np

from ..messages import Behavior, WorldObject
from ..transforms import Transform
from .astar import astar, nearest_free, smooth
from .controller import Command, Controller
from .grid import ROBOT_RADIUS_M, OccupancyGrid

LOOK_SWEEP_RAD = math.radians(25)
STALLS_TO_GIVE_UP = 4  # collisions on the way to one goal before settling for near enough, or giving it up
NEAR_ENOUGH_M = 1.0
HALF_WIDTH_M = 0.35  # the Husky's half width (0.67 m wide): the tightest clearance a path may keep
MAX_BUMPS = 12
PROGRESS_WINDOW = 8  # cycles of "moving" that must get the robot at least MIN_PROGRESS_M from where it was
MIN_PROGRESS_M = 0.4  # remembered collision spots (the oldest are forgotten: the robot may have been wrong)


class MotionStatus(StrEnum):
    """What the executive's motion for one cycle means (the module docstring); ``CONFIRMING`` is the
    closed loop's: at a seen target's goal, looking again before the arm goes."""

    MOVING = "moving"
    LOOKING = "looking"
    ARRIVED = "arrived"
    EXPLORING = "exploring"
    BLOCKED = "blocked"
    RECOVERING = "recovering"
    NO_PATH = "no_path"
    CONFIRMING = "confirming"


@dataclass(frozen=True)
class Motion:
    status: MotionStatus
    commands: tuple[Command, ...]
    path: tuple[tuple[float, float], ...] = ()
    goal: tuple[float, float, float] | None = None

    @property
    def duration_s(self) -> float:
        return float(sum(c.dt_s for c in self.commands))


@dataclass
class Executive:
    grid: OccupancyGrid
    controller: Controller = field(default_factory=Controller)
    arrive_tol_m: float = 0.3
    robot_radius_m: float = ROBOT_RADIUS_M
    _looks: int = 0
    _last_target: tuple | None = None
    _last: tuple[float, float, float] | None = None
    _expected_move: float = 0.0
    _expected_turn: float = 0.0
    _stalls: int = 0
    _target_stalls: int = 0
    _moving_cycles: int = 0
    _recent: list = field(default_factory=list)
    bumps: list = field(default_factory=list)  # may be shared with the pipeline, so goals avoid them too

    def plan(self, start_xy: tuple[float, float], goal_xy: tuple[float, float],
             objects: Iterable[WorldObject] = (), *, radius_m: float | None = None,
             use_bumps: bool = True) -> list[tuple[float, float]] | None:
        """A path of map points from start to goal (smoothed), or None when the goal cannot be reached."""
        blocked = planning_mask(self.grid, objects, self.bumps if use_bumps else (), radius_m or self.robot_radius_m,
                                free_at=start_xy)
        res = self.grid.resolution
        start = self.grid.to_cell(*start_xy)
        goal = nearest_free(blocked, self.grid.to_cell(*goal_xy), max_radius=int(1.0 / res) + 1)
        if goal is None:
            return None
        cells = astar(blocked, start, goal)
        if cells is None:
            return None
        pts = [self.grid.to_point(c) for c in smooth(blocked, cells)[1:]]
        if goal == self.grid.to_cell(*goal_xy):
            end = (goal_xy[0], goal_xy[1])
            pts = pts[:-1] + [end] if pts else [end]
        return pts

    def act(self, pose: Transform, behavior: Behavior | None, objects: Iterable[WorldObject] = ()) -> Motion:
        x, y, yaw = pose.translation[0], pose.translation[1], pose.yaw
        self._recent.append((x, y))
        del self._recent[:-PROGRESS_WINDOW]
        creeping = (len(self._recent) == PROGRESS_WINDOW and self._moving_cycles >= PROGRESS_WINDOW
                    and max(math.dist(self._recent[0], p) for p in self._recent) < MIN_PROGRESS_M)
        if creeping:  # "moving" for a while without getting anywhere: treat it as a collision
            self._moving_cycles = 0
            self._stalls += 1
            self._target_stalls += 2
            return self._emit(Motion(MotionStatus.RECOVERING, self._recovery()), 0.05, 0.1)
        if self._check_stall((x, y, yaw)):
            if self._expected_move > 0:  # it hit something ahead: remember it as an obstacle
                bx, by = x + 0.6 * math.cos(yaw), y + 0.6 * math.sin(yaw)
                self.bumps.append((bx, by))  # kept apart from the grid: lidar beams pass over it
                del self.bumps[:-MAX_BUMPS]
            return self._emit(Motion(MotionStatus.RECOVERING, self._recovery()), 0.05, 0.1)
        if behavior is None or behavior.goal is None:
            self._last_target = None
            turn = self.controller.turn(yaw, yaw + math.pi / 4)
            return self._emit(Motion(MotionStatus.EXPLORING, tuple(turn)), 0.0, math.pi / 4)
        gx, gy, gyaw = behavior.goal
        key = (behavior.target, round(gx, 1), round(gy, 1))  # ids of hypotheses are particle-local
        if self._last_target is None or key[0] != self._last_target[0] or math.dist(key[1:], self._last_target[1:]) > 0.3:
            self._looks = 0
            self._target_stalls = 0
            self._last_target = key
        d_goal = math.hypot(gx - x, gy - y)
        if d_goal <= self.arrive_tol_m or (self._target_stalls >= STALLS_TO_GIVE_UP and d_goal <= NEAR_ENOUGH_M):
            return self._at_goal(pose, behavior)  # there, or as near as the clutter lets it get
        if self._target_stalls >= STALLS_TO_GIVE_UP:
            self._target_stalls = 0
            return self._emit(Motion(MotionStatus.BLOCKED, (), (), behavior.goal), 0.0)
        target_id = behavior.target
        obstacles = [o for o in objects if o.id != target_id and not o.is_predicted]
        path = self.plan((x, y), (gx, gy), obstacles)
        if path is None:  # squeeze: the body's half width, no remembered bumps
            path = self.plan((x, y), (gx, gy), obstacles, radius_m=HALF_WIDTH_M, use_bumps=False)
        if path is None:
            turn = self.controller.turn(yaw, yaw + math.pi / 4)
            return self._emit(Motion(MotionStatus.NO_PATH, tuple(turn), (), behavior.goal), 0.0, math.pi / 4)
        cmds, end, arrived = self.controller.follow((x, y, yaw), path, goal_yaw=gyaw, arrive_tol_m=0.05)
        moved = math.hypot(end[0] - x, end[1] - y)
        self._moving_cycles += 1
        return self._emit(Motion(MotionStatus.MOVING, tuple(cmds), tuple(path), behavior.goal), moved, _turned(cmds))

    def _at_goal(self, pose: Transform, b: Behavior) -> Motion:
        gx, gy, gyaw = b.goal  # type: ignore[misc]
        yaw = pose.yaw
        if not b.target_is_predicted:
            cmds = self.controller.turn(yaw, gyaw)
            return self._emit(Motion(MotionStatus.ARRIVED, tuple(cmds), (), b.goal), 0.0, _turned(cmds))
        # Looking for a hypothesized target: face it, then sweep left and right of it.
        sweep = (0.0, LOOK_SWEEP_RAD, -LOOK_SWEEP_RAD)[self._looks % 3]
        self._looks += 1
        cmds = self.controller.turn(yaw, gyaw + sweep)
        return self._emit(Motion(MotionStatus.LOOKING, tuple(cmds), (), b.goal), 0.0, _turned(cmds))

    def _recovery(self) -> tuple[Command, ...]:
        """Escape moves, a different one after each stall: back off and turn either way, then forward
        and turn, then small moves alone. Each command runs on its own, so one blocked move does not
        stop the next."""
        v, w = self.controller.v_mps, self.controller.w_radps
        back, fwd = Command(-v, 0.0, 0.25 / v), Command(v, 0.0, 0.15 / v)
        left, right = Command(0.0, w, (math.pi / 3) / w), Command(0.0, -w, (math.pi / 3) / w)
        small = (Command(-v, 0.0, 0.08 / v), Command(v, 0.0, 0.08 / v), Command(0.0, w, 0.3 / w), Command(0.0, -w, 0.3 / w))
        moves = [(back, left), (back, right), (fwd, left), (fwd, right), small]
        return moves[(self._stalls - 1) % len(moves)]

    def reset_target(self) -> None:
        self._looks = 0
        self._target_stalls = 0
        self._last_target = None

    @property
    def looks(self) -> int:
        """Cycles spent looking at the current hypothesized target."""
        return self._looks

    def _check_stall(self, pose: tuple[float, float, float]) -> bool:
        stalled = False
        if self._last is not None:
            moved = math.dist(pose[:2], self._last[:2])
            turned = abs((pose[2] - self._last[2] + math.pi) % (2 * math.pi) - math.pi)
            if self._expected_move > 0.1 and moved < 0.2 * self._expected_move:
                stalled = True
            elif self._expected_move <= 0.1 and self._expected_turn > 0.2 and turned < 0.2 * self._expected_turn:
                stalled = True
        self._last = pose
        self._stalls += int(stalled)
        self._target_stalls += int(stalled)
        return stalled

    def _emit(self, m: Motion, expected_move: float, expected_turn: float = 0.0) -> Motion:
        if m.status is not MotionStatus.MOVING:
            self._moving_cycles = 0
        self._expected_move = expected_move
        self._expected_turn = expected_turn
        return m


def planning_mask(grid: OccupancyGrid, objects: Iterable[WorldObject] = (), bumps: Iterable[tuple[float, float]] = (),
                  radius_m: float = ROBOT_RADIUS_M, free_at: tuple[float, float] | None = None) -> np.ndarray:
    """Cells the robot's centre may not enter: the inflated lidar grid, the footprints of mapped objects
    (below the lidar plane) and places where it bumped into something, all grown by ``radius_m``.

    ``free_at``: the robot's own position; the disk of its half width around it is free (the robot
    stands there), so a robot inside an inflated margin can still plan its way out."""
    blocked = grid.blocked(radius_m).copy()
    boxes = [(o.position[0], o.position[1], 0.5 * max(o.size[0], o.size[1])) for o in objects]
    boxes += [(bx, by, 0.1) for bx, by in bumps]
    for x, y, half in boxes:
        h = half + radius_m
        r0, c0 = grid.to_cell(x - h, y - h)
        r1, c1 = grid.to_cell(x + h, y + h)
        blocked[r0 : r1 + 1, c0 : c1 + 1] = True
    if free_at is not None:
        r, c = grid.to_cell(*free_at)
        k = max(0, int(HALF_WIDTH_M / grid.resolution))
        rr, cc = np.ogrid[-k : k + 1, -k : k + 1]
        disk = rr * rr + cc * cc <= k * k
        r0, c0 = max(r - k, 0), max(c - k, 0)
        r1, c1 = min(r + k + 1, blocked.shape[0]), min(c + k + 1, blocked.shape[1])
        sub = disk[r0 - (r - k) : r1 - (r - k), c0 - (c - k) : c1 - (c - k)]
        blocked[r0:r1, c0:c1] &= ~sub
    return blocked


def _turned(cmds) -> float:
    return float(sum(abs(c.w_radps) * c.dt_s for c in cmds))
