"""The executive: from the chosen behavior's goal to velocity commands for one perception cycle.

It plans with A* on the lidar occupancy grid (plus the footprints of mapped objects, which sit below
the lidar plane), follows the path with the speed-limited controller and reports what happened:

- ``moving``: on the way to the goal;
- ``looking``: at the goal of a hypothesized target; it turns to face where the target should be and
  sweeps a little, so the next map update confirms or refutes the hypothesis;
- ``arrived``: at the goal of a seen target (the task can end there);
- ``exploring``: no behavior to pursue; it turns in place to see more;
- ``blocked``: it bumped into unseen things ``STALLS_TO_GIVE_UP`` times on the way to this goal and is
  not within ``NEAR_ENOUGH_M`` of it (within, it counts as at the goal), or it found no path to it
  ``NO_PATH_TO_GIVE_UP`` cycles in a row: the caller should have the pipeline pick another viewpoint
  (``Pipeline.mark_looked``);
- ``no_path``: no path to the goal even squeezing past obstacles at the body's half width; it turns in
  place to see more, and after ``NO_PATH_TO_FORGET`` such cycles forgets the remembered bumps (they may
  be what walls it in: a bump is placed from a pose estimate that can be off);
- ``recovering``: it commanded motion but odometry shows it did not move or turn (or it has been
  ``moving`` for ``PROGRESS_WINDOW`` cycles without ``MIN_PROGRESS_M`` of headway) (a collision with
  something the lidar and the detectors do not see, e.g. a can on the floor): it marks small obstacles
  across the front of the robot, backs off the way it came, then turns, and plans around the marks.

Paths keep ``CLEARANCE_M`` from obstacles where they can (the Husky's corners reach 0.6 m from its
centre when it turns, so a path at the planning radius grazes door frames), and fall back to the
planning radius, then to the body's half width.

The body (``_guard``, ``footprint.BodyCheck``): every command sequence is checked against the 0.99 x
0.67 m rectangle over the grid's occupied cells and the bump marks. A turn in place without room goes
the other way round, or after a short move back (or forward) that leaves room; a straight move stops
short of what it would hit. A stall in the leading turn marks nothing ahead (nothing ahead was hit);
that turn is remembered (``turn_blocks``) and not tried the same way again from that spot.

Verification (``verify_target``): at a seen target the frame confirms, the caller may ask for a second
look from another side before acting: the executive then drives to a stand-off rotated by
``VERIFY_ANGLE_RAD`` about the target (the first reachable of a few), while the behavior still targets
the same object, and reports ``arrived`` there. A detector's false positive on some other object is
rarely repeated from a different side; a real target is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Iterable

import numpy as np

from ..messages import Behavior, WorldObject
from ..transforms import Transform
from .astar import astar, nearest_free, smooth
from .controller import Command, Controller
from .footprint import BodyCheck
from .goals import SIGHT_MARGIN_M, in_sight
from .grid import ROBOT_RADIUS_M, OccupancyGrid

LOOK_SWEEP_RAD = math.radians(25)
STALLS_TO_GIVE_UP = 4  # collisions on the way to one goal before settling for near enough, or giving it up
NEAR_ENOUGH_M = 1.0
HALF_WIDTH_M = 0.35  # the Husky's half width (0.67 m wide): the tightest clearance a path may keep
MAX_BUMPS = 24  # bump marks remembered (three per collision; the oldest are forgotten)
BUMP_AHEAD_M = 0.55  # a forward collision is marked across the front: this far ahead of the centre,
BUMP_LATERAL_M = (0.0, 0.25, -0.25)  # at these offsets to either side
BACK_OFF_M = 0.4  # the first escape retraces this much of the way the robot came
CLEARANCE_M = 0.55  # preferred distance of a path's centre line from obstacles
NO_PATH_TO_FORGET = 2
NO_PATH_TO_GIVE_UP = 4
VERIFY_ANGLE_RAD = math.radians(40)
# the arm goes from the second viewpoint and grasps only within 2.5 m of the true target (closed_loop's
# MAX_APPROACH_M): a first confirmation from 2.2-2.4 m put the second there too, and with the drift of a
# cluttered room the grasp fell short (2.6-2.9 m). A ball in a box is in view from about 1.5 to 1.9 m.
VERIFY_MAX_RADIUS_M = 1.9
VERIFY_KEEP_M = 1.0  # the behavior's target within this of the verified one counts as the same
PROGRESS_WINDOW = 8  # cycles of "moving" that must get the robot at least MIN_PROGRESS_M from where it was
MIN_PROGRESS_M = 0.4  # remembered collision spots (the oldest are forgotten: the robot may have been wrong)
MAKE_ROOM_M = (-0.1, -0.2, -0.3, -0.4, 0.1, 0.2, 0.3)  # moves tried before a turn the body has no room for
TURN_BLOCK_M = 0.2  # a turn that stalled is not tried the same way again within this of where it stalled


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


@dataclass(frozen=True)
class Verification:
    """A second look at a seen target: where it is, its class, where the first confirmation was seen
    from, and the other viewpoint (None: none reachable, the first view has to do)."""

    target_xy: tuple[float, float]
    class_name: str
    viewpoint: tuple[float, float]
    goal: tuple[float, float, float] | None
    hits: int = 0  # frames at the second viewpoint that confirmed the target


@dataclass
class Executive:
    grid: OccupancyGrid
    controller: Controller = field(default_factory=Controller)
    arrive_tol_m: float = 0.3  # at the goal when the path's end (the goal, or the free cell nearest it) is
    settle_tol_m: float = 0.12  # this near: a ball in a box is in view only from about 1.5 to 1.9 m away
    robot_radius_m: float = ROBOT_RADIUS_M
    _looks: int = 0
    _last_target: tuple | None = None
    _last: tuple[float, float, float] | None = None
    _last_before: tuple[float, float, float] | None = None
    _expected_move: float = 0.0
    _expected_turn: float = 0.0
    _stalls: int = 0
    _target_stalls: int = 0
    _moving_cycles: int = 0
    _recent: list = field(default_factory=list)
    _no_path: int = 0
    _first_turn: float = 0.0  # the signed angle of the last commands' leading turn in place (0: none)
    turn_blocks: list = field(default_factory=list)  # (x, y, sign): turns in place that stalled there
    bumps: list = field(default_factory=list)  # may be shared with the pipeline, so goals avoid them too
    verification: Verification | None = None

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
        objects = list(objects)
        behavior = self._verifying(behavior, objects)
        x, y, yaw = pose.translation[0], pose.translation[1], pose.yaw
        self._recent.append((x, y))
        del self._recent[:-PROGRESS_WINDOW]
        self.turn_blocks[:] = [b for b in self.turn_blocks if math.dist(b[:2], (x, y)) < TURN_BLOCK_M]
        creeping = (len(self._recent) == PROGRESS_WINDOW and self._moving_cycles >= PROGRESS_WINDOW
                    and max(math.dist(self._recent[0], p) for p in self._recent) < MIN_PROGRESS_M)
        if creeping:  # "moving" for a while without getting anywhere: treat it as a collision
            self._moving_cycles = 0
            self._stalls += 1
            self._target_stalls += 2
            return self._emit(Motion(MotionStatus.RECOVERING, self._recovery((x, y, yaw))), 0.05, 0.1)
        if self._check_stall((x, y, yaw)):
            if self._turn_stalled((x, y, yaw)):  # the leading turn did not happen: nothing ahead to mark
                self.turn_blocks.append((x, y, math.copysign(1.0, self._first_turn)))
            elif self._expected_move > 0:  # it hit something ahead: remember it as an obstacle
                c, s = math.cos(yaw), math.sin(yaw)
                for off in BUMP_LATERAL_M:  # where along the front is not known: mark all of it
                    self.bumps.append((x + BUMP_AHEAD_M * c - off * s, y + BUMP_AHEAD_M * s + off * c))
                del self.bumps[:-MAX_BUMPS]  # kept apart from the grid: lidar beams pass over it
            return self._emit(Motion(MotionStatus.RECOVERING, self._recovery((x, y, yaw))), 0.05, 0.1)
        if behavior is None or behavior.goal is None:
            self._last_target = None
            turn = self._guard((x, y, yaw), self.controller.turn(yaw, yaw + math.pi / 4))
            return self._emit_guarded(Motion(MotionStatus.EXPLORING, turn), (x, y, yaw))
        gx, gy, gyaw = behavior.goal
        key = (behavior.target, round(gx, 1), round(gy, 1))  # ids of hypotheses are particle-local
        if self._last_target is None or key[0] != self._last_target[0] or math.dist(key[1:], self._last_target[1:]) > 0.3:
            self._looks = 0
            self._target_stalls = 0
            self._last_target = key
        d_goal = math.hypot(gx - x, gy - y)
        if d_goal <= self.settle_tol_m or (self._target_stalls >= STALLS_TO_GIVE_UP and d_goal <= NEAR_ENOUGH_M):
            return self._at_goal(pose, behavior)  # there, or as near as the clutter lets it get
        if self._target_stalls >= STALLS_TO_GIVE_UP:
            self._target_stalls = 0
            return self._emit(Motion(MotionStatus.BLOCKED, (), (), behavior.goal), 0.0)
        target_id = behavior.target
        obstacles = [o for o in objects if o.id != target_id and not o.is_predicted]
        path = self.plan((x, y), (gx, gy), obstacles, radius_m=CLEARANCE_M)
        if path is None:
            path = self.plan((x, y), (gx, gy), obstacles)
        if path is None:  # squeeze: the body's half width (bumps are real collisions: still avoided)
            path = self.plan((x, y), (gx, gy), obstacles, radius_m=HALF_WIDTH_M)
        if path is not None and d_goal <= self.arrive_tol_m and math.dist((x, y), path[-1]) <= self.settle_tol_m:
            return self._at_goal(pose, behavior)  # the goal's own cell is blocked: the nearest free one it is
        if path is None:
            self._no_path += 1
            if self._no_path >= NO_PATH_TO_GIVE_UP:
                self._no_path = 0
                self._target_stalls = 0
                return self._emit(Motion(MotionStatus.BLOCKED, (), (), behavior.goal), 0.0)
            if self._no_path >= NO_PATH_TO_FORGET:
                self.bumps.clear()  # in place: the pipeline's policy shares the list
            turn = self._guard((x, y, yaw), self.controller.turn(yaw, yaw + math.pi / 4))
            return self._emit_guarded(Motion(MotionStatus.NO_PATH, turn, (), behavior.goal), (x, y, yaw))
        cmds, _, _ = self.controller.follow((x, y, yaw), path, goal_yaw=gyaw, arrive_tol_m=0.05)
        self._moving_cycles += 1
        return self._emit_guarded(Motion(MotionStatus.MOVING, self._guard((x, y, yaw), cmds), tuple(path), behavior.goal),
                                  (x, y, yaw))

    def _at_goal(self, pose: Transform, b: Behavior) -> Motion:
        gx, gy, gyaw = b.goal  # type: ignore[misc]
        at = (float(pose.translation[0]), float(pose.translation[1]), pose.yaw)
        if not b.target_is_predicted:
            cmds = self._guard(at, self.controller.turn(at[2], gyaw))
            return self._emit_guarded(Motion(MotionStatus.ARRIVED, cmds, (), b.goal), at)
        # Looking for a hypothesized target: face it, then sweep left and right of it.
        sweep = (0.0, LOOK_SWEEP_RAD, -LOOK_SWEEP_RAD)[self._looks % 3]
        self._looks += 1
        cmds = self._guard(at, self.controller.turn(at[2], gyaw + sweep))
        return self._emit_guarded(Motion(MotionStatus.LOOKING, cmds, (), b.goal), at)

    def guard(self, pose: Transform, commands: Iterable[Command]) -> tuple[Command, ...]:
        """``commands`` as the body can run them from ``pose`` among the known obstacles (``_guard``);
        the closed loop's look-again turns go through it too."""
        return self._guard((float(pose.translation[0]), float(pose.translation[1]), pose.yaw), list(commands))

    def _guard(self, pose: tuple[float, float, float], commands: list[Command]) -> tuple[Command, ...]:
        """The commands checked against the body (``footprint.BodyCheck``: the 0.99 x 0.67 m rectangle
        swept along each command over the grid's occupied cells and the bump marks). A turn in place the
        body has no room for is made the other way round when that way is free, else preceded by the
        first move of ``MAKE_ROOM_M`` (back first) after which either way is free, and the cycle ends
        with that turn (the next one re-plans from there); a straight move stops short of what it would
        hit, and the cycle ends there. When nothing is left (no room to move at all in the known map) the
        commands go as they were: the stall detection and the escapes below take over."""
        if not commands:
            return ()
        check = BodyCheck(self.grid, pose, self.bumps)
        v, w = self.controller.v_mps, self.controller.w_radps
        x, y, yaw = pose
        out: list[Command] = []

        def turn_ok(px: float, py: float, pyaw: float, a: float) -> bool:
            if any(math.copysign(1.0, a) == b[2] and math.dist(b[:2], (px, py)) < TURN_BLOCK_M for b in self.turn_blocks):
                return False  # it stalled turning this way here: something the map does not show
            return check.turn_free(px, py, pyaw, a)

        for c in commands:
            if c.v_mps == 0.0 and c.w_radps != 0.0:
                a = c.w_radps * c.dt_s
                if turn_ok(x, y, yaw, a):
                    out.append(c)
                    yaw += a
                    continue
                other = a - math.copysign(2 * math.pi, a)
                if turn_ok(x, y, yaw, other):
                    out.append(Command(0.0, math.copysign(w, other), abs(other) / w))
                    yaw += other
                    continue
                for d in MAKE_ROOM_M:
                    if check.free_run(x, y, yaw, d) != d:
                        continue
                    nx, ny = x + d * math.cos(yaw), y + d * math.sin(yaw)
                    turn = next((t for t in (a, other) if turn_ok(nx, ny, yaw, t)), None)
                    if turn is not None:
                        out += [Command(math.copysign(v, d), 0.0, abs(d) / v), Command(0.0, math.copysign(w, turn), abs(turn) / w)]
                        return tuple(out)
                break
            if c.v_mps != 0.0 and c.w_radps == 0.0:
                d = c.v_mps * c.dt_s
                f = check.free_run(x, y, yaw, d)
                if f == d:
                    out.append(c)
                    x, y = x + d * math.cos(yaw), y + d * math.sin(yaw)
                    continue
                if abs(f) > 0.02:
                    out.append(Command(c.v_mps, 0.0, abs(f / c.v_mps)))
                break
            out.append(c)  # an arc or a wait: the controller makes none
        return tuple(out) if out else tuple(commands)

    def _recovery(self, pose: tuple[float, float, float]) -> tuple[Command, ...]:
        """Escape moves, a different one after each stall: back off and turn either way, then forward
        and turn, then small moves alone; of these, starting with the stall's turn, the first the body can
        run among the known obstacles (``footprint.BodyCheck``), else the stall's own. Each command runs on
        its own, so one blocked move does not stop the next."""
        v, w = self.controller.v_mps, self.controller.w_radps
        back, fwd = Command(-v, 0.0, 0.25 / v), Command(v, 0.0, 0.15 / v)
        left, right = Command(0.0, w, (math.pi / 3) / w), Command(0.0, -w, (math.pi / 3) / w)
        small = (Command(-v, 0.0, 0.08 / v), Command(v, 0.0, 0.08 / v), Command(0.0, w, 0.3 / w), Command(0.0, -w, 0.3 / w))
        retrace = (Command(-v, 0.0, BACK_OFF_M / v),)  # straight back: where it just came from was free
        moves = [retrace, (back, left), (back, right), (fwd, left), (fwd, right), small]
        k = (self._stalls - 1) % len(moves)
        check = BodyCheck(self.grid, pose, self.bumps)
        for i in range(len(moves)):
            m = moves[(k + i) % len(moves)]
            if check.commands_free(pose, m):
                return m
        return moves[k]

    def reset_target(self) -> None:
        self._looks = 0
        self._target_stalls = 0
        self._last_target = None
        self._no_path = 0
        self.verification = None

    def verify_target(self, pose: Transform, target: WorldObject, objects: Iterable[WorldObject] = ()) -> Verification:
        """Start a second look at ``target`` (seen, confirmed from ``pose``): the first reachable
        viewpoint at the same distance (at most ``VERIFY_MAX_RADIUS_M``: the arm goes from there),
        rotated by +-1 then +-2 ``VERIFY_ANGLE_RAD`` about the target."""
        x, y = float(pose.translation[0]), float(pose.translation[1])
        tx, ty = float(target.position[0]), float(target.position[1])
        r, a0 = math.hypot(x - tx, y - ty), math.atan2(y - ty, x - tx)
        r = min(r, VERIFY_MAX_RADIUS_M)
        obstacles = [o for o in objects if o.id != target.id and not o.is_predicted]
        goal = None
        walls = self.grid.walls()
        near = 0.5 * math.hypot(target.size[0], target.size[1]) + SIGHT_MARGIN_M
        for k in (1, -1, 2, -2):
            a = a0 + k * VERIFY_ANGLE_RAD
            gx, gy = tx + r * math.cos(a), ty + r * math.sin(a)
            if not self.grid.is_free(gx, gy) or not in_sight(self.grid, walls, (gx, gy), (tx, ty), near):
                continue
            path = self.plan((x, y), (gx, gy), obstacles)
            if path is not None and math.dist(path[-1], (gx, gy)) < 0.3:
                goal = (gx, gy, math.atan2(ty - gy, tx - gx))
                break
        self.verification = Verification((tx, ty), target.class_name, (x, y), goal)
        return self.verification

    def _verifying(self, behavior: Behavior | None, objects: list[WorldObject]) -> Behavior | None:
        """The behavior with the verification viewpoint as its goal while it targets the object being
        verified; a behavior for anything else ends the verification."""
        v = self.verification
        if v is None or behavior is None:
            return behavior
        target = next((o for o in objects if o.id == behavior.target), None)
        same = (not behavior.target_is_predicted and behavior.target_class == v.class_name and target is not None
                and math.dist(target.position[:2], v.target_xy) < VERIFY_KEEP_M)
        if not same:
            self.verification = None
            return behavior
        return replace(behavior, goal=v.goal) if v.goal is not None else behavior

    def verification_unreachable(self) -> None:
        """The second viewpoint could not be reached: the first view has to do."""
        if self.verification is not None:
            self.verification = replace(self.verification, goal=None)

    @property
    def looks(self) -> int:
        """Cycles spent looking at the current hypothesized target."""
        return self._looks

    def _check_stall(self, pose: tuple[float, float, float]) -> bool:
        stalled = False
        self._last_before = self._last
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

    def _turn_stalled(self, pose: tuple[float, float, float]) -> bool:
        """Did the stall happen in the commands' leading turn in place (the heading is not where that turn
        should have left it)? Then the robot did not drive at all, and it is that turn that has no room."""
        if not self._first_turn or self._last_before is None:
            return False
        err = (pose[2] - (self._last_before[2] + self._first_turn) + math.pi) % (2 * math.pi) - math.pi
        return abs(err) > 0.3

    def _emit_guarded(self, m: Motion, pose: tuple[float, float, float]) -> Motion:
        """``_emit`` with the move and turn the (guarded) commands should make."""
        x, y, yaw = pose
        for c in m.commands:
            yaw += c.w_radps * c.dt_s
            x, y = x + c.v_mps * c.dt_s * math.cos(yaw), y + c.v_mps * c.dt_s * math.sin(yaw)
        return self._emit(m, math.hypot(x - pose[0], y - pose[1]), _turned(m.commands))

    def _emit(self, m: Motion, expected_move: float, expected_turn: float = 0.0) -> Motion:
        if m.status is not MotionStatus.MOVING:
            self._moving_cycles = 0
        if m.status not in (MotionStatus.NO_PATH, MotionStatus.RECOVERING):  # a path, or a new goal
            self._no_path = 0
        self._expected_move = expected_move
        self._expected_turn = expected_turn
        lead = m.commands[0] if m.commands else None
        self._first_turn = lead.w_radps * lead.dt_s if lead is not None and lead.v_mps == 0.0 else 0.0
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
