import numpy as np

from toolkit.classes import CLASS_NAMES
from toolkit.mapping import MapConfig, SemanticMap
from toolkit.mapping.particle import Predicted

from maphelpers import make_frame


def _map_with_ball_hypotheses(positions, **cfg):
    """One particle per position, each hypothesizing the ball there."""
    m = SemanticMap(MapConfig(particles=len(positions), bounds=(-5, -5, 5, 5), **cfg), np.random.default_rng(0))
    for p, pos in zip(m.particles, positions):
        p.predicted.append(Predicted(p.new_id(), CLASS_NAMES.index("ball"), np.array(pos, float), np.eye(3) * 0.01))
    return m


def test_hypothesis_in_view_and_not_detected_loses_weight():
    m = _map_with_ball_hypotheses([(2.0, 0.0, 0.06), (-2.0, 0.0, 0.06)])  # ahead / behind the robot
    m.observe(make_frame(0, 0, 0, 0), [], {"ball"})
    w = m.weights()
    assert w[0] < 0.25 * w[1]


def test_no_negative_evidence_when_occluded_or_class_not_mapped():
    m = _map_with_ball_hypotheses([(2.0, 0.0, 0.06), (-2.0, 0.0, 0.06)])
    m.observe(make_frame(0, 0, 0, 0, depth=0.6), [], {"ball"})  # something right in front of the camera
    assert np.allclose(m.weights(), 0.5)
    m = _map_with_ball_hypotheses([(2.0, 0.0, 0.06), (-2.0, 0.0, 0.06)])
    m.observe(make_frame(0, 0, 0, 0), [], {"box"})  # the ball detector did not run
    assert np.allclose(m.weights(), 0.5)


def test_beyond_sensing_range_is_no_evidence():
    m = _map_with_ball_hypotheses([(2.0, 0.0, 0.06), (-2.0, 0.0, 0.06)], sensing_range=1.5)
    m.observe(make_frame(0, 0, 0, 0), [], {"ball"})
    assert np.allclose(m.weights(), 0.5)


def test_refuted_hypothesis_is_resampled_into_unexplored_space():
    from toolkit.messages import Annotation

    m = SemanticMap(MapConfig(particles=1, bounds=(-5, -5, 5, 5)), np.random.default_rng(0))
    m.annotate([Annotation("exists", "ball")])
    p = m.particles[0]
    p.predicted[0].mean = np.array([2.0, 0.0, 0.06])  # put it where the camera will look
    first = p.predicted[0].id
    for t in range(3):
        m.observe(make_frame(0, 0, 0, t * 10**8), [], {"ball"})
    q = m.particles[0].predicted
    assert len(q) == 1 and q[0].id != first  # refuted, then hypothesized again
    cell = m.grid
    ij = np.argmin(np.linalg.norm(cell.centres[:, :2] - q[0].mean[:2], axis=1))
    assert not cell.observed[ij]


def test_a_class_found_less_reliably_loses_less_per_miss():
    """set_detection: the running detectors' measured recall; a miss of the ball weighs log(1 - p v)."""
    ahead = [(2.0, 0.0, 0.06), (-2.0, 0.0, 0.06)]
    full = _map_with_ball_hypotheses(ahead)
    full.observe(make_frame(0, 0, 0, 0), [], {"ball"})
    weak = _map_with_ball_hypotheses(ahead)
    weak.set_detection({"ball": 0.4, "box": 0.99})
    weak.observe(make_frame(0, 0, 0, 0), [], {"ball"})
    lost_full = full.particles[0].predicted[0].logmiss
    lost_weak = weak.particles[0].predicted[0].logmiss
    assert lost_full < lost_weak < 0  # still evidence, less of it
    assert np.isclose(lost_weak / lost_full, np.log1p(-0.4) / np.log1p(-0.85), rtol=0.05)  # fully in view here
    capped = _map_with_ball_hypotheses(ahead)
    capped.set_detection({"ball": 0.99})  # no detector is trusted more than MapConfig.p_detect
    capped.observe(make_frame(0, 0, 0, 0), [], {"ball"})
    assert np.isclose(capped.particles[0].predicted[0].logmiss, lost_full)


def test_set_detection_refuses_a_probability_outside_0_1():
    import pytest

    m = _map_with_ball_hypotheses([(2.0, 0.0, 0.06)])
    with pytest.raises(ValueError, match="ball"):
        m.set_detection({"ball": 1.5})
