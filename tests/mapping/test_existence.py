"""Existence of seen objects: calibrated detections raise it, visible misses lower it, and a landmark
below the threshold leaves the worlds (so language hypotheses take its place)."""

from __future__ import annotations

import numpy as np
import pytest

from toolkit.messages import Annotation, Detection
from toolkit.mapping import MapConfig, SemanticMap

from maphelpers import make_frame, make_obs


def _map(**cfg):
    return SemanticMap(MapConfig(particles=1, bounds=(-5, -5, 5, 5), **cfg), np.random.default_rng(0))


def _calibrated(score, p_true, evidence, p=(2.0, 0.0, 0.1)):
    o = make_obs("ball", p, score=score)
    det = Detection("ball", (150, 110, 170, 130), score, "ball", p_true, evidence)
    return o.__class__(**{**o.__dict__, "detection": det})


def _balls(m):
    return [o for o in m.best().objects if o.class_name == "ball" and not o.is_predicted]


def test_a_strong_detection_is_an_object_and_visible_misses_remove_it():
    m = _map()
    m.observe(make_frame(0, 0, 0, 0), [make_obs("ball", (2.0, 0.0, 0.1), score=0.9)], {"ball"})
    (b,) = _balls(m)
    assert b.existence > 0.85
    m.observe(make_frame(0, 0, 0, 10**8), [], {"ball"})  # in view, not detected
    assert 0.5 < _balls(m)[0].existence < b.existence
    for t in (2, 3):  # a few more clear misses and it is no longer believed real
        m.observe(make_frame(0, 0, 0, t * 10**8), [], {"ball"})
    assert _balls(m) == []


def test_misses_count_only_for_classes_whose_detectors_ran():
    m = _map()
    m.observe(make_frame(0, 0, 0, 0), [make_obs("ball", (2.0, 0.0, 0.1), score=0.9)], {"ball"})
    for t in range(1, 5):
        m.observe(make_frame(0, 0, 0, t * 10**8), [], {"box"})
    assert len(_balls(m)) == 1


def test_detections_scoring_like_false_positives_never_make_an_object():
    m = _map()
    m.annotate([Annotation("exists", "ball")])
    m.observe(make_frame(0, 0, 0, 0), [_calibrated(0.38, 0.3, -2.5)], {"ball"})
    # uncertain (P(real) 0.3): not a seen object, but a hypothesis worth a closer look
    q = m.best().object("obj0")
    assert q.class_name == "ball" and q.is_predicted and q.existence == pytest.approx(0.3, abs=1e-6)
    for t in range(1, 4):  # the detector keeps firing, but at scores its false positives have
        m.observe(make_frame(0, 0, 0, t * 10**8), [_calibrated(0.38, 0.3, -2.5)], {"ball"})
    assert _balls(m) == []
    lay = m.particles[0].layer
    assert lay.size == 1 and lay.exist[0] < -3  # the landmark is kept (it can come back), not believed
    assert any(q.class_name == "ball" for q in m.best().objects if q.is_predicted)  # still searched for
    for t in range(4, 8):  # good views of a real ball there bring it back
        m.observe(make_frame(0, 0, 0, t * 10**8), [_calibrated(0.9, 0.97, 2.0)], {"ball"})
    (b,) = _balls(m)
    assert b.existence > 0.8
    assert not any(q.class_name == "ball" for q in m.best().objects if q.is_predicted)


def test_a_refuted_container_no_longer_satisfies_a_relation():
    m = _map()
    m.annotate([Annotation("relation", "ball", "inside", "box")])
    box = make_obs("box", (2.0, 0.0, 0.2), score=0.9, extent=(0.5, 0.4, 0.4))
    ball = make_obs("ball", (2.0, 0.0, 0.15), score=0.9)
    m.observe(make_frame(0, 0, 0, 0), [box, ball], {"ball", "box"})
    rels = m.best().relations
    assert any(r.relation == "inside" for r in rels)
    for t in range(1, 4):  # the box is seen, the ball never again
        m.observe(make_frame(0, 0, 0, t * 10**8), [make_obs("box", (2.0, 0.0, 0.2), score=0.9, extent=(0.5, 0.4, 0.4))],
                  {"ball", "box"})
    w = m.best()
    assert not any(r.relation == "inside" and not w.object(r.subject).is_predicted for r in w.relations)


def test_giving_up_on_a_place_refutes_what_is_uncertain_there_and_resamples_elsewhere():
    m = SemanticMap(MapConfig(particles=4, bounds=(-5, -5, 5, 5)), np.random.default_rng(0))
    m.annotate([Annotation("exists", "ball")])
    # a believed box and an uncertain ball at (2, 0); the ball hypothesis in every world is that landmark
    box = make_obs("box", (2.4, 0.0, 0.2), score=0.9, extent=(0.5, 0.4, 0.4))
    m.observe(make_frame(0, 0, 0, 0), [box, _calibrated(0.38, 0.3, -2.5)], {"ball", "box"})
    assert any(o.class_name == "ball" and o.is_predicted for o in m.best().objects)
    refuted = m.give_up((2.0, 0.0), radius=0.6)
    assert refuted >= 1
    for w in m.hypotheses():
        balls = [o for o in w.objects if o.class_name == "ball"]
        # nothing of class ball is in any world near the given-up place any more ...
        assert all(np.hypot(*(np.asarray(o.position[:2]) - (2.0, 0.0))) > 0.6 for o in balls)
        # ... but the annotation still is, elsewhere (the ball exists somewhere not yet looked at)
        assert any(o.is_predicted for o in balls)
    # the believed box stays a seen object
    assert any(o.class_name == "box" and not o.is_predicted for o in m.best().objects)
    assert m.grid.observed[np.linalg.norm(m.grid.centres[:, :2] - (2.0, 0.0), axis=1) <= 0.6].all()
    assert m.give_up((2.0, 0.0), radius=0.6) == 0  # nothing left to refute there


def test_a_taken_object_and_what_the_detectors_made_of_it_leave_the_map_but_its_box_stays():
    m = SemanticMap(MapConfig(particles=2, bounds=(-5, -5, 5, 5)), np.random.default_rng(0))
    box = make_obs("box", (2.0, 0.0, 0.2), score=0.9, extent=(0.5, 0.4, 0.4))
    ball = make_obs("ball", (2.0, 0.0, 0.1), score=0.9)
    # the crackers-box detector fires on the ball in its box: a second landmark on the same spot
    false_cb = make_obs("crackers_box", (2.04, 0.03, 0.1), score=0.9)
    far_ball = make_obs("ball", (-2.0, 1.0, 0.1), score=0.9)
    for t in range(3):
        m.observe(make_frame(0, 0, 0, t * 10**8), [box, ball, false_cb, far_ball], {"ball", "box", "crackers_box"})
    def seen():
        return sorted((o.class_name, round(o.position[0])) for o in m.best().objects if not o.is_predicted)

    assert seen() == [("ball", -2), ("ball", 2), ("box", 2), ("crackers_box", 2)]
    assert m.take((2.01, 0.01), "ball") == 2 * len({id(p.layer) for p in m.particles})
    assert seen() == [("ball", -2), ("box", 2)]  # the other ball and the box it was in stay
    for w in m.hypotheses():
        assert not any(o.class_name in ("ball", "crackers_box") and abs(o.position[0] - 2.0) < 0.3 for o in w.objects)


def test_giving_up_on_a_container_makes_other_containers_likelier_for_its_hypotheses():
    from toolkit.classes import CLASS_NAMES
    from toolkit.mapping.keys import Parent
    from toolkit.mapping.semantic_map import GIVE_UP_SLOT_LOGMISS

    m = SemanticMap(MapConfig(particles=4, bounds=(-5, -5, 5, 5)), np.random.default_rng(1))
    m.annotate([Annotation("relation", "ball", "inside", "box")])
    m.observe(make_frame(0, 0, 0, 0), [make_obs("box", (2.0, 1.0, 0.2), score=0.95, extent=(0.5, 0.4, 0.4))], {"box"})
    ball = CLASS_NAMES.index("ball")
    holders = {id(p.layer): p.layer for p in m.particles for q in p.predicted if q.class_name == "ball" and q.parent
               and q.parent[0] == Parent.LANDMARK}
    assert holders, "no world put the ball in the seen box"
    before = {k: lay.slot_logmiss[:, ball].copy() for k, lay in holders.items()}
    m.give_up((2.0, 1.0), radius=0.6)
    for k, lay in holders.items():  # each layer's box keeps a fifth of its weight for the ball
        assert lay.slot_logmiss[0, ball] == pytest.approx(before[k][0] + GIVE_UP_SLOT_LOGMISS)
