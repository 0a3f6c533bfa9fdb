"""A speed-limited path follower for a skid-steer base: turn in place, then drive straight.

Each call covers at most ``max_step_m`` of path (the paper limits the robot to about 0.3 m per
perception cycle) and returns velocity commands ``(v, w, dt)`` within the Husky's limits, so the
simulator (or a robot driver) executes them and the motion time is the sum of the ``dt``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..transforms import wrap_angle

HUSKY_MAX_V = 1.0  # m/s
HUSKY_MAX_W = 2.0  # rad/s


@dataclass(frozen=True)
class Command:
    v_mps: float
    w_radps: float
    dt_s: float


@dataclass
class Controller:
    max_step_m: float = 0.3  # path length per perception cycle
    v_mps: float = 0.5  # cruise speed (Husky max 1.0 m/s)
    w_radps: float = 1.0  # turn rate (Husky max 2.0 rad/s)
    heading_tol_rad: float = 0.15  # drive straight once the heading error is below this

    def __post_init__(self) -> None:
        self.v_mps = min(self.v_mps, HUSKY_MAX_V)
        self.w_radps = min(self.w_radps, HUSKY_MAX_W)

    def turn(self, yaw: float, target_yaw: float, max_rad: float | None = None) -> list[Command]:
        err = wrap_angle(target_yaw - yaw)
        if max_rad is not None:
            err = max(-max_rad, min(max_rad, err))
        if abs(err) < 1e-3:
            return []
        return [Command(0.0, math.copysign(self.w_radps, err), abs(err) / self.w_radps)]

    def follow(self, pose: tuple[float, float, float], path: list[tuple[float, float]], goal_yaw: float | None = None,
               arrive_tol_m: float = 0.1) -> tuple[list[Command], tuple[float, float, float], bool]:
        """Commands that move ``pose`` (x, y, yaw) along ``path`` by at most ``max_step_m``.

        Returns the commands, the pose they should reach (as the controller predicts it) and whether the
        end of the path is reached (then it also turns to ``goal_yaw``).
        """
        x, y, yaw = pose
        budget = self.max_step_m
        cmds: list[Command] = []
        for wx, wy in path:
            d = math.hypot(wx - x, wy - y)
            if d < 1e-3:
                continue
            want = math.atan2(wy - y, wx - x)
            if abs(wrap_angle(want - yaw)) > self.heading_tol_rad:
                cmds += self.turn(yaw, want)
                yaw = want
            step = min(d, budget)
            cmds.append(Command(self.v_mps, 0.0, step / self.v_mps))
            x += step * math.cos(yaw)
            y += step * math.sin(yaw)
            budget -= step
            if budget <= 1e-6:
                break
        end = path[-1] if path else (x, y)
        arrived = math.hypot(end[0] - x, end[1] - y) <= arrive_tol_m
        if arrived and goal_yaw is not None:
            cmds += self.turn(yaw, goal_yaw)
            yaw = goal_yaw
        return cmds, (x, y, yaw), arrived


def motion_time_s(cmds: list[Command]) -> float:
    return float(sum(c.dt_s for c in cmds))
