"""Behavior distribution over particles and the paper's policy.

Each particle's world i gives p(beta | instruction, world_i); the particle weight is p(world_i).
Behaviors of different particles that mean the same thing (same type, same class, targets within
``MERGE_DISTANCE_M`` and both seen or both hypothesized) are merged, so the distribution is over
behaviors in space, not over particle-local ids:  P(beta) = sum_i p(beta | ..., world_i) p(world_i).
The policy picks beta* = argmax psi(beta) P(beta) with psi = exp(-d^2 / 10), d the distance from the
robot to the behavior's goal (the paper's choice). With unmerged behaviors this is exactly the paper's
argmax over (beta, i) of psi p(beta | ..., world_i) p(world_i).

Commitment (``Commitment``): two targets of nearly equal score make the argmax flip as the particles'
weights jitter and the path lengths change with every step, and the robot swings between two goals.
The chosen target is kept while the robot gains on it; a challenger takes over only with a score
``SWITCH_MARGIN`` times the kept one's, or once the commitment lapses: the kept target's probability
fell below ``EVIDENCE_DROP`` of what it was when chosen (the map learned something), or the path to it
grew ``HEADWAY_SLACK_M`` beyond the shortest it has been (the robot is not getting there).

While the executive verifies a seen target it confirmed (the second look, from another viewpoint,
before the arm goes) the policy holds that target (``Commitment.hold``): no challenger's margin takes
over, and it stays the choice while the behavior model's nearest-first ranking hides it from the
candidates (of two objects that fit the words only the nearer is a candidate, and the way to the
second viewpoint can cross the line between them), up to ``HOLD_CYCLES`` cycles running; a lapse on
evidence still ends it.

While the robot is still on its way (the path to the kept goal longer than ``TRAVEL_M``) a hypothesized
target lapses on evidence only below ``EVIDENCE_DROP_PREDICTED``: its probability is the weight of the
one or few particles that drew it (about 1/N each where every particle drew its own new box in an open
yard), which halves and doubles as the weights are renormalized, not because the map learned anything
about a place the robot has not reached. With the seen targets' 0.5 the robot took up a new far-off
hypothesis every cycle or two in the yards and reached none (outdoor-far EP worlds 5 and 9: the first
task out of cycles; docs/results.md, v7). At the goal what the robot sees is evidence, and the 0.5
holds: a place it cannot see into from there (clutter) is given up as its probability sinks, instead
of being looked at until the cycles run out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Sequence

from ..messages import Behavior, WorldHypothesis, WorldObject

MERGE_DISTANCE_M = 0.5
PSI_SCALE = 10.0
SWITCH_MARGIN = 1.5
EVIDENCE_DROP = 0.5
EVIDENCE_DROP_PREDICTED = 0.2  # a hypothesized target's while the robot travels to it (the module docstring)
TRAVEL_M = 2.0  # path metres to the kept goal beyond which the robot is still travelling
HEADWAY_SLACK_M = 1.0
KEEP_RADIUS_M = 1.0  # the kept target is the candidate of its type and class this near (hypotheses move)
HOLD_CYCLES = 8  # cycles running a held target may be missing from the candidates (module docstring)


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


@dataclass
class Commitment:
    """The target the policy keeps (see the module docstring); ``None`` fields: nothing kept yet."""

    behavior_type: str | None = None
    class_name: str | None = None
    predicted: bool = False
    xy: tuple[float, float] = (0.0, 0.0)
    probability: float = 0.0  # its probability when chosen
    best_distance_m: float = math.inf
    goal: tuple[float, float] | None = None  # the kept target's last goal (goals.goal_near keeps it)
    switches: int = 0  # times a different target was taken up while one was kept
    lapses: int = 0  # times the commitment lapsed
    hold: tuple[str, float, float] | None = None  # class, x, y of a target being verified (module docstring)
    last_probability: float = 0.0  # the kept target's probability the last time it was a candidate
    absent: int = 0  # cycles running the held target has been missing from the candidates

    def _is_kept(self, o: WorldObject) -> bool:
        return (o.class_name == self.class_name and o.is_predicted == self.predicted
                and math.dist(o.position[:2], self.xy) < KEEP_RADIUS_M)

    def holding(self) -> bool:
        """The kept target is the one being verified."""
        h = self.hold
        return (h is not None and self.behavior_type is not None and not self.predicted
                and self.class_name == h[0] and math.dist(self.xy, h[1:]) < KEEP_RADIUS_M)

    def find(self, candidates: Sequence[Candidate], objects: Sequence[WorldObject] = ()) -> Candidate | None:
        """The kept target among ``candidates``; while it is held and missing there, its object among
        ``objects`` (the top world's) at the probability it last had, for ``HOLD_CYCLES`` cycles running."""
        if self.behavior_type is None:
            return None
        near = [c for c in candidates if c.behavior.type == self.behavior_type and self._is_kept(c.target)]
        if near:
            self.absent = 0
            kept = min(near, key=lambda c: math.dist(c.target.position[:2], self.xy))
            self.last_probability = kept.probability
            return kept
        objs = [o for o in objects if self._is_kept(o)]
        if not self.holding() or not objs or self.absent >= HOLD_CYCLES:
            return None
        self.absent += 1
        o = min(objs, key=lambda o: math.dist(o.position[:2], self.xy))
        b = Behavior(self.behavior_type, o.id, o.class_name, self.last_probability, None, o.is_predicted)
        return Candidate(b, self.last_probability, o, ())

    def goal_for(self, target: WorldObject) -> tuple[float, float] | None:
        """The goal to keep for ``target`` when it is the kept target."""
        if (self.behavior_type is None or self.goal is None or target.class_name != self.class_name
                or target.is_predicted != self.predicted or math.dist(target.position[:2], self.xy) >= KEEP_RADIUS_M):
            return None
        return self.goal

    def release_near(self, xy: tuple[float, float], radius_m: float) -> None:
        """The place near ``xy`` was given up: keep nothing there."""
        if self.behavior_type is not None and math.dist(self.xy, xy) < radius_m:
            self.behavior_type = None

    def take(self, chosen: Candidate | None, distance_m: float) -> None:
        if chosen is None:
            self.behavior_type = None
            return
        o = chosen.target
        same = (self.behavior_type == chosen.behavior.type and self.class_name == o.class_name
                and self.predicted == o.is_predicted and math.dist(self.xy, o.position[:2]) < KEEP_RADIUS_M)
        if not same:
            self.switches += int(self.behavior_type is not None)
            self.probability, self.best_distance_m = chosen.probability, distance_m
            self.last_probability, self.absent = chosen.probability, 0
        self.behavior_type, self.class_name, self.predicted = chosen.behavior.type, o.class_name, o.is_predicted
        self.xy = (float(o.position[0]), float(o.position[1]))
        g = chosen.behavior.goal
        self.goal = (float(g[0]), float(g[1])) if g is not None else None
        self.best_distance_m = min(self.best_distance_m, distance_m)


def choose_committed(candidates: Sequence[Candidate], robot_xy: tuple[float, float],
                     goal_of: Callable[[WorldObject], tuple[float, float, float]],
                     distance: Callable[[tuple[float, float, float]], float], commitment: Commitment,
                     objects: Sequence[WorldObject] = ()) -> Candidate | None:
    """``choose`` with ``commitment``: the kept target stays unless a challenger beats it by
    ``SWITCH_MARGIN`` (never while it is held) or the commitment has lapsed; ``commitment`` is updated
    with the choice. ``objects`` (the top world's) keep a held target missing from the candidates."""
    best = choose(candidates, robot_xy, goal_of, distance)
    kept = commitment.find(candidates, objects)
    if best is None or kept is None:
        commitment.take(best, distance(best.behavior.goal) if best is not None and best.behavior.goal else math.inf)
        return best
    kept_best = choose([kept], robot_xy, goal_of, distance)
    assert kept_best is not None
    d_kept = distance(kept_best.behavior.goal) if kept_best.behavior.goal else math.inf
    travelling = d_kept > TRAVEL_M
    drop = EVIDENCE_DROP_PREDICTED if kept.target.is_predicted and travelling else EVIDENCE_DROP
    lapsed = (kept.probability < drop * commitment.probability
              or d_kept > commitment.best_distance_m + HEADWAY_SLACK_M)
    if lapsed:
        commitment.lapses += 1
        commitment.behavior_type = None  # a fresh commitment to whatever wins now, even the same target
        pick = best
    elif best.score > SWITCH_MARGIN * kept_best.score and not commitment.holding():
        pick = best
    else:
        pick = kept_best
    commitment.take(pick, distance(pick.behavior.goal) if pick.behavior.goal else math.inf)
    return pick
