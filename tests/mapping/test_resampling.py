import numpy as np

from toolkit.classes import CLASS_NAMES
from toolkit.mapping import MapConfig, SemanticMap
from toolkit.mapping.keys import Assoc
from toolkit.mapping.metric import FrameObservations
from toolkit.mapping.particle import Predicted

from maphelpers import make_frame, make_obs


def test_resampling_when_ess_falls_below_threshold():
    m = SemanticMap(MapConfig(particles=10, bounds=(-5, -5, 5, 5)), np.random.default_rng(0))
    for i, p in enumerate(m.particles):
        where = (2.0, 0.0, 0.06) if i < 8 else (-2.0, 0.0, 0.06)  # 8 of 10 put the ball in view
        p.predicted.append(Predicted(p.new_id(), CLASS_NAMES.index("ball"), np.array(where), np.eye(3) * 0.01))
    m.observe(make_frame(0, 0, 0, 0), [], {"ball"})
    assert m.resamples == 1
    assert np.allclose(m.weights(), 0.1)
    assert m.effective_sample_size() > 9.99
    # each in-view particle kept 0.15 of its weight: 8 * 0.15 / (8 * 0.15 + 2) = 37.5 % of the mass
    in_view = sum(q.mean[0] > 0 for p in m.particles for q in p.predicted)
    assert 2 <= in_view <= 5


def test_no_resampling_while_ess_is_high():
    m = SemanticMap(MapConfig(particles=10, bounds=(-5, -5, 5, 5)), np.random.default_rng(0))
    m.observe(make_frame(0, 0, 0, 0), [make_obs("box", (2.0, 0.0, 0.17))], {"box"})
    assert m.resamples == 0


def test_copies_share_a_layer_until_they_diverge():
    m = SemanticMap(MapConfig(particles=6, bounds=(-5, -5, 5, 5), resample_threshold=1.0), np.random.default_rng(0))
    m.observe(make_frame(0, 0, 0, 0), [make_obs("box", (2.0, 0.0, 0.17))], {"box"})
    shared = m.particles[0].layer
    assert all(p.layer is shared for p in m.particles)
    # force a divergence: one particle's next observation is a new object, the others' the old one
    before = shared.size
    a, b = m.particles[0], m.particles[1]
    b.layer = shared.copy()  # what _update does on write
    b.layer.apply(FrameObservations(10**8, np.zeros(3), np.zeros(3), [make_obs("mug", (2.0, 1.0, 0.05))]), ((0, Assoc.NEW),))
    assert a.layer.size == before and b.layer.size == before + 1  # the copy is independent (gtsam.ISAM2(other))
    assert a.layer.isam.calculateEstimate().size() < b.layer.isam.calculateEstimate().size()


def test_layer_sharing_is_exact():
    """Copy-on-write changes the cost, not the result: same seed, same map with sharing off."""
    from toolkit.messages import Annotation

    def build(share):
        m = SemanticMap(MapConfig(particles=8, bounds=(-5, -5, 5, 5), share_layers=share), np.random.default_rng(4))
        m.annotate([Annotation("relation", "ball", "inside", "box")])
        rng = np.random.default_rng(5)
        for t in range(8):
            f = make_frame(0.1 * t, 0.0, 0.05 * t, t * 10**8)
            obs = [make_obs("box", np.add((2.5, 0.4, 0.17), rng.normal(0, 0.1, 3)), score=0.6),
                   make_obs("mug", np.add((2.2, -0.5, 0.05), rng.normal(0, 0.1, 3)), score=0.5)]
            m.predict(f.base_pose, f.stamp_ns)
            m.observe(f, obs, {"box", "mug", "ball"})
        return m, [(round(h.weight, 9), tuple((o.class_name, tuple(round(v, 6) for v in o.position)) for o in h.objects))
                   for h in m.hypotheses()]

    shared, a = build(True)
    alone, b = build(False)
    assert a == b
    assert len({id(p.layer) for p in shared.particles}) < len({id(p.layer) for p in alone.particles}) == 8
