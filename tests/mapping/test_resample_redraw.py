"""Resampling's copies of a particle: hypotheses over unexplored space drawn anew with
``redraw_unexplored``, hypotheses in seen containers copied as they are (docs/mapping.md)."""

import math

import numpy as np
import pytest

from toolkit.mapping import MapConfig, SemanticMap
from toolkit.mapping.keys import Parent
from toolkit.mapping.oracle import oracle_observations_gt
from toolkit.messages import Annotation

ANNOTATIONS = [Annotation("exists", "box"), Annotation("exists", "ball"), Annotation("relation", "ball", "inside", "box")]
CLASSES = {"ball", "box"}


def _map_after_one_look(redraw: bool) -> SemanticMap:
    try:
        from toolkit.sim.simulator import Simulator
        from toolkit.sim.world import load_world
    except ImportError as e:
        pytest.skip(f"simulator not available: {e}")
    world = load_world("indoor-controlled")
    sim = Simulator(world, seed=0)
    m = SemanticMap(MapConfig(particles=10, bounds=world.bounds, sensing_range=world.sensing_range,
                              redraw_unexplored=redraw), np.random.default_rng(0))
    m.annotate(ANNOTATIONS)
    f = sim.frame()
    m.predict(sim.odom_pose, f.stamp_ns)
    m.observe(f, oracle_observations_gt(world, f, CLASSES, np.random.default_rng(1)), CLASSES)
    return m


def _balls(p):
    return [q for q in p.predicted if q.class_name == "ball"]


def _free_root(p, q) -> bool:
    """Whether the hypothesis hangs (through other hypotheses) off nothing seen."""
    while q.parent is not None:
        if q.parent[0] == Parent.LANDMARK:
            return False
        q = p.find(q.parent[1])
    return True


def _resample_onto(m: SemanticMap, i: int) -> None:
    """Every particle's weight on particle ``i``: systematic resampling copies it N times."""
    for k, p in enumerate(m.particles):
        p.log_w = 0.0 if k == i else -1e9
    m._normalize()
    m._resample()


def _source(m: SemanticMap, seen: bool) -> int:
    for i, p in enumerate(m.particles):
        balls = _balls(p)
        if balls and all(_free_root(p, q) != seen for q in balls):
            return i
    pytest.skip(f"no particle put the ball {'in a seen box' if seen else 'over unexplored space'} in this draw")


@pytest.mark.parametrize("redraw", [False, True])
def test_copies_of_a_new_box_hypothesis(redraw):
    m = _map_after_one_look(redraw)
    i = _source(m, seen=False)
    xy = _balls(m.particles[i])[0].mean[:2].copy()
    _resample_onto(m, i)
    where = [tuple(np.round(_balls(p)[0].mean[:2], 3)) for p in m.particles]
    assert where[0] == tuple(np.round(xy, 3))  # the first copy keeps its draw
    same = sum(math.dist(w, xy) < 1e-2 for w in where)
    if redraw:
        assert same < len(where) // 2  # the copies drew their own places
        assert all(p.predicted for p in m.particles)  # every annotation is hypothesized again
    else:
        assert same == len(where)  # N copies of one draw: all the belief on one spot


def test_copies_keep_a_hypothesis_in_a_seen_box():
    m = _map_after_one_look(True)
    i = _source(m, seen=True)
    parents = {q.parent for q in _balls(m.particles[i])}
    _resample_onto(m, i)
    for p in m.particles:
        assert {q.parent for q in _balls(p)} == parents
