"""Behavior distribution over particles and the paper's policy.

Each particle's world i gives p(beta | instruction, world_i); the particle weight is p(world_i).
Behaviors of different particles that mean the same thing (same type, same class, targets within
``MERGE_DISTANCE_M`` and both seen or both hypothesized) are merged, so the distribution is over
behaviors in space, not over particle-local ids:  P(beta) = sum_i p(beta | ..., world_i) p(world_i).
The policy picks beta* = argmax psi(beta) P(beta) with psi = exp(-d^2 / 10), d the distance from the
robot to the behavior's goal (the paper's choice). With unmerged behaviors this is exactly the paper's
argmax over (beta, i) of psi p(beta | ..., world_i) p(world_i).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Sequence

from ..messages import Behavior, WorldHypothesis, WorldObject

MERGE_DISTANCE_M = 0.5
PSI_SCALE = 10.0


def psi(distance_m: float) -> float:
    return math.exp(-(distance_m**2) / PSI_SCALE)


@dataclass(frozen=True)
class Candidate:
    """A behavior with its marginal probability over particles and the object it targets."""

    behavior: Behavior
    probability: float  # sum over particles of p(beta | ..., world_i) p(world_i)
    target: WorldObject
    particles: tuple[int, ...]
    score: float = 0.0  # psi * probability, once a goal is set


def aggregate(per_world: Sequence[tuple[WorldHypothesis, Sequence[Behavior]]]) -> list[Candidate]:
    """Merge the per-particle behavior distributions into one, best first."""
    items = []
    for world, behaviors in per_world:
        for b in behaviors:
            try:
                obj = world.object(b.target)
            except KeyError:
                continue
            items.append((b.probability * world.weight, b, obj, world.particle))
    items.sort(key=lambda t: (-t[0], t[1].type, t[1].target, t[3]))
    clusters: list[list] = []  # [prob, behavior, obj, particles]
    for p, b, obj, part in items:
        for cl in clusters:
            cb, co = cl[1], cl[2]
            if (cb.type == b.type and co.class_name == obj.class_name and co.is_predicted == obj.is_predicted
                    and math.dist(co.position[:2], obj.position[:2]) < MERGE_DISTANCE_M):
                cl[0] += p
                cl[3].append(part)
                break
        else:
            clusters.append([p, b, obj, [part]])
    out = [Candidate(b, p, o, tuple(parts)) for p, b, o, parts in clusters]
    out.sort(key=lambda c: -c.probability)
    return out


def choose(candidates: Sequence[Candidate], robot_xy: tuple[float, float],
           goal_of: Callable[[WorldObject], tuple[float, float, float]],
           distance: Callable[[tuple[float, float, float]], float] | None = None) -> Candidate | None:
    """beta* = argmax psi(d(robot, goal)) P(beta); goals come from ``goal_of`` (computed lazily), d from
    ``distance(goal)`` (default: straight-line distance; the pipeline passes the path length).

    Candidates are visited best-probability first and the search stops once P(beta) falls below the best
    score found (psi <= 1), so only a few goals are computed.
    """
    best: Candidate | None = None
    for c in candidates:
        if best is not None and c.probability < best.score:
            break
        goal = goal_of(c.target)
        d = distance(goal) if distance is not None else math.dist(robot_xy, goal[:2])
        s = psi(d) * c.probability
        if best is None or s > best.score:
            b = replace(c.behavior, goal=goal, probability=c.probability, target_is_predicted=c.target.is_predicted,
                        target_class=c.behavior.target_class or c.target.class_name)
            best = replace(c, behavior=b, score=s)
    return best
