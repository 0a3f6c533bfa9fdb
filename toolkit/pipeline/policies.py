"""The policy stages: the paper's goal policy for robots, and a null policy for tools that only map.

``GoalPolicy.choose``: beta* = argmax psi(d) P(beta) (``planning.policy``) over the behaviors of every
world, d the path length to a reachable goal next to the target on the executive's obstacle mask
(lidar grid, mapped objects, places it bumped into). Places the executive looked at without the
map settling them are discounted (``mark_looked``).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Sequence

import numpy as np

from ..messages import WorldHypothesis, WorldObject
from ..planning.astar import path_distances
from ..planning.executive import HALF_WIDTH_M, planning_mask
from ..planning.goals import ViewGeometry, goal_near
from ..planning.grid import OccupancyGrid
from ..planning.policy import Candidate, Commitment, aggregate, choose, choose_committed
from ..transforms import Transform
from .stages import PerWorld

UNREACHABLE_FACTOR = 2.0  # psi's distance to a goal no known path reaches: this times the straight line
LOOKED_RADIUS_M = 0.6  # a behavior's target this close to a looked-at place is discounted
LOOKED_DISCOUNT = 0.5  # per look: a place looked at twice keeps a quarter of its probability


class GoalPolicy:
    """The paper's policy with goals the executive can reach. ``bumps`` is shared with the executive."""

    infers_behaviors = True

    def __init__(self, grid: OccupancyGrid, view: ViewGeometry | None = None,
                 bumps: list[tuple[float, float]] | None = None, commitment: Commitment | None = None) -> None:
        self.grid = grid
        self.commitment = commitment  # keep the target while gaining on it (planning.policy); None: plain argmax
        self.view = view or ViewGeometry()
        self.looked: list[tuple[float, float]] = []
        self.bumps = bumps if bumps is not None else []  # places the executive bumped into something
        self.viewpoints: list[tuple[tuple[float, float], tuple[float, float]]] = []

    def choose(self, per_world: PerWorld, robot: Transform,
               top: WorldHypothesis | None) -> tuple[list[Candidate], Candidate | None]:
        rxy = (robot.translation[0], robot.translation[1])
        cands = self._discount_looked(aggregate(per_world))
        # Goals must be reachable on the executive's obstacle mask, and psi's distance is the path length.
        seen = [o for o in top.objects if not o.is_predicted] if top is not None else []
        blocked = planning_mask(self.grid, seen, self.bumps, free_at=rxy)
        start = self.grid.to_cell(*rxy)
        reach = path_distances(blocked, start)
        res = self.grid.resolution
        squeeze: list[tuple[np.ndarray, np.ndarray]] = []  # (mask, path lengths) at the body's half width, made when first needed

        def squeezed(k: int) -> tuple[np.ndarray, np.ndarray]:
            """k = 0: the body's half width; 1: also without the bump marks (the executive forgets them when
            they block every path, and a bump in a doorway after a collision with its frame would shut it)."""
            while len(squeeze) <= k:
                tight = planning_mask(self.grid, seen, self.bumps if not squeeze else (), radius_m=HALF_WIDTH_M, free_at=rxy)
                squeeze.append((tight, path_distances(tight, start)))
            return squeeze[k]

        def goal_of(o: WorldObject) -> tuple[float, float, float]:
            keep = self.commitment.goal_for(o) if self.commitment is not None else None
            tried = self._tried(o.position)
            goal = goal_near(o, rxy, self.grid, view=self.view, avoid=tried, blocked=blocked, reach=reach, keep=keep,
                             sight_only=True)
            for k in (0, 1):
                if goal is not None:
                    break
                # no reachable stand-off sees the target at the full margin (a doorway narrowed by a
                # drifting wall): the executive squeezes through at the body's half width, so a spot with a
                # clear view may be chosen there before one that looks at the target through a wall
                tight, lengths = squeezed(k)
                goal = goal_near(o, rxy, self.grid, view=self.view, avoid=tried, blocked=tight, reach=lengths, keep=keep,
                                 sight_only=True)
            if goal is None:
                goal = goal_near(o, rxy, self.grid, view=self.view, avoid=tried, blocked=blocked, reach=reach, keep=keep)
            assert goal is not None  # without sight_only there is always a spot
            return goal

        def distance(goal: tuple[float, float, float]) -> float:
            cell = self.grid.to_cell(goal[0], goal[1])
            steps = reach[cell] if self.grid.contains(goal[0], goal[1]) else -1
            if steps < 0 and self.grid.contains(goal[0], goal[1]):  # a goal the squeeze reaches: its path there
                steps = next((int(lengths[cell]) for _, lengths in squeeze if lengths[cell] >= 0), -1)
            return steps * res if steps >= 0 else UNREACHABLE_FACTOR * math.dist(rxy, goal[:2])

        if self.commitment is not None:
            return cands, choose_committed(cands, rxy, goal_of, distance, self.commitment,
                                           top.objects if top is not None else ())
        return cands, choose(cands, rxy, goal_of, distance)

    def mark_looked(self, xy: tuple[float, float], viewpoint: tuple[float, float] | None = None) -> None:
        """Behaviors targeting ``xy`` are discounted by ``LOOKED_DISCOUNT`` from now on, and goals there
        avoid ``viewpoint``."""
        self.looked.append((float(xy[0]), float(xy[1])))
        self._avoid(xy, viewpoint)

    def verifying(self, target: tuple[str, float, float] | None) -> None:
        """The executive verifies the seen target of this class at this place (None: nothing): the
        commitment holds it meanwhile (``planning.policy.Commitment.hold``)."""
        if self.commitment is not None:
            self.commitment.hold = target

    def another_side(self, xy: tuple[float, float], viewpoint: tuple[float, float]) -> bool:
        """The robot looked at ``xy`` from ``viewpoint`` and saw nothing there. When no viewpoint was tried
        for that place before, goals there avoid this one from now on and True is returned (look from
        another side before the place is discounted); else False (give the place up: ``mark_looked``)."""
        if self._tried(xy):
            return False
        self._avoid(xy, viewpoint)
        return True

    def _avoid(self, xy: tuple[float, float], viewpoint: tuple[float, float] | None) -> None:
        """Nothing is kept near ``xy`` any more, and goals there avoid ``viewpoint``."""
        if self.commitment is not None:
            self.commitment.release_near(xy, LOOKED_RADIUS_M)
        if viewpoint is not None:
            self.viewpoints.append(((float(xy[0]), float(xy[1])), (float(viewpoint[0]), float(viewpoint[1]))))

    def _tried(self, xy: Sequence[float]) -> list[tuple[float, float]]:
        """The viewpoints already tried for the place at ``xy``."""
        return [vp for place, vp in self.viewpoints if math.dist(place, xy[:2]) < LOOKED_RADIUS_M]

    def _discount_looked(self, cands: list[Candidate]) -> list[Candidate]:
        if not self.looked:
            return cands
        out = []
        for c in cands:
            n = sum(1 for p in self.looked if math.dist(p, c.target.position[:2]) < LOOKED_RADIUS_M)
            if n:
                c = replace(c, probability=c.probability * LOOKED_DISCOUNT**n)
            out.append(c)
        out.sort(key=lambda c: -c.probability)
        return out


class NullPolicy:
    """Chooses nothing and needs no behaviors: the pipeline maps and localizes only (``aptk map eval``)."""

    infers_behaviors = False

    def choose(self, per_world: PerWorld, robot: Transform,
               top: WorldHypothesis | None) -> tuple[list[Candidate], Candidate | None]:
        return [], None

    def mark_looked(self, xy: tuple[float, float], viewpoint: tuple[float, float] | None = None) -> None:
        return None

    def verifying(self, target: tuple[str, float, float] | None) -> None:
        return None

    def another_side(self, xy: tuple[float, float], viewpoint: tuple[float, float]) -> bool:
        return False
