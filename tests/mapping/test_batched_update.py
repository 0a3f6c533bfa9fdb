"""The map update's shared passes give what the pass per group gives, bit for bit: one visibility pass for
every (layer, association) group's negative evidence, each layer's estimate read variable by variable, a
hypothesis's stream built only when one is sampled."""

from __future__ import annotations

import numpy as np

from toolkit.classes import CLASS_NAMES
from toolkit.mapping import MapConfig, SemanticMap
from toolkit.mapping import hypotheses as hyp
from toolkit.mapping.metric import FrameObservations, MetricLayer
from toolkit.mapping.keys import Assoc
from toolkit.mapping.streams import DecisionStreams
from toolkit.mapping.visibility import View
from toolkit.messages import Annotation

from maphelpers import K, make_frame, make_obs


def _cluttered_depth(seed: int = 0) -> np.ndarray:
    """A depth image with near blocks (occluders), far wall and holes (no return), so that every branch of
    the visibility test is taken."""
    rng = np.random.default_rng(seed)
    d = np.full((K.height, K.width), 3.5, np.float32)
    for _ in range(12):
        x, y = rng.integers(0, K.width - 40), rng.integers(0, K.height - 30)
        d[y:y + rng.integers(5, 30), x:x + rng.integers(5, 40)] = rng.uniform(0.5, 3.0)
    d[rng.random(d.shape) < 0.05] = 0.0
    return d


def test_visibility_of_several_sets_in_one_pass_is_each_sets_own_pass():
    frame = make_frame(0.0, 0.0, 0.3, 0, depth=_cluttered_depth())
    view = View(frame, MapConfig(bounds=(-5, -5, 5, 5)))
    rng = np.random.default_rng(1)

    def pts(n):  # ahead of the robot, some out of view, out of range or behind it
        return np.column_stack([rng.uniform(-1.0, 5.5, n), rng.uniform(-3.0, 3.0, n), rng.uniform(0.0, 1.2, n)])

    parts = [(pts(40), rng.uniform(0.02, 0.4, 40), None), (pts(0), 0.06, None), (pts(25), 0.06, rng.uniform(0.02, 0.2, 25)),
             (pts(1), np.array([0.1]), 0.05), (pts(60), rng.uniform(0.02, 0.4, 60), 0.1)]
    together = view.visibility_many(parts)
    alone = [view.visibility(p, h, tolerance=t) for p, h, t in parts]
    assert [len(v) for v in together] == [40, 0, 25, 1, 60]
    for a, b in zip(together, alone):
        assert a.tobytes() == b.tobytes()
    assert 0 < sum(int(np.count_nonzero(v)) for v in together) < 126  # some seen, some not
    pm = view.visibility_many(parts, min_pixels=0.0)
    for (p, h, t), v in zip(parts, pm):
        assert v.tobytes() == view.visibility(p, h, min_pixels=0.0, tolerance=t).tobytes()


def _run(frames_obs, *, one_pass_per_group: bool, monkeypatch) -> tuple[SemanticMap, int]:
    """A map over the frames; with ``one_pass_per_group`` every group's queries go to the view one set at a
    time (what the update did before it asked them in one pass). Returns the map and the most groups whose
    negative evidence one pass served."""
    most = [0]
    many = View.visibility_many

    def counted(self, parts, *, min_pixels=None):
        most[0] = max(most[0], len(parts))
        if not one_pass_per_group:
            return many(self, parts, min_pixels=min_pixels)
        return [many(self, [p], min_pixels=min_pixels)[0] for p in parts]

    monkeypatch.setattr(View, "visibility_many", counted)
    m = SemanticMap(MapConfig(particles=10, bounds=(-5, -5, 5, 5)), np.random.default_rng(0), streams=DecisionStreams(0))
    m.annotate([Annotation("relation", "ball", "inside", "box"), Annotation("exists", "chair")])
    for frame, obs in frames_obs:
        m.observe(frame, obs, {"box", "ball", "chair", "table"})
    monkeypatch.setattr(View, "visibility_many", many)
    return m, most[0]


def _state(m: SemanticMap) -> list[bytes]:
    out = []
    for p in m.particles:
        lay = p.layer
        out.append(repr(p.log_w).encode())
        for a in (lay.mean, lay.cov, lay.exist, lay.slot_logmiss, lay.slot_sector, lay.alpha, lay.last_est):
            out.append(np.ascontiguousarray(a).tobytes())
        for q in p.predicted:
            out += [q.id.encode(), np.asarray(q.mean).tobytes(), repr(q.logmiss).encode()]
    return out


def test_negative_evidence_of_all_groups_in_one_pass_is_the_same_map(monkeypatch):
    # two boxes close together, seen with wide covariances from a moving robot, and a table: particles
    # associate differently, so a frame has several (layer, association) groups, each with its own evidence
    rng = np.random.default_rng(3)
    frames_obs = []
    for i in range(14):
        x, yaw = 0.1 * i, 0.05 * (i % 5)
        obs = [make_obs("box", (2.6 + rng.normal(0, 0.12), 0.0 + rng.normal(0, 0.12), 0.15), sigma=0.15, score=0.8),
               make_obs("box", (2.6 + rng.normal(0, 0.12), 0.35 + rng.normal(0, 0.12), 0.15), sigma=0.15, score=0.6),
               make_obs("table", (3.2, -0.9, 0.4), sigma=0.08, extent=(0.8, 0.6, 0.75))]
        frames_obs.append((make_frame(x, 0.0, yaw, i * 200_000_000, depth=_cluttered_depth(i)), obs[: 1 + i % 3]))
    a, most = _run(frames_obs, one_pass_per_group=False, monkeypatch=monkeypatch)
    b, _ = _run(frames_obs, one_pass_per_group=True, monkeypatch=monkeypatch)
    assert most >= 4  # one pass served several groups' landmark and slot queries
    assert len({id(p.layer) for p in a.particles}) > 1
    assert _state(a) == _state(b)


def test_a_layers_estimates_read_one_by_one_are_the_whole_estimate():
    lay = MetricLayer(MapConfig(bounds=(-5, -5, 5, 5)))
    believed = np.zeros(3)
    for i in range(6):
        odom = np.array([0.2 * i, 0.02 * i, 0.03 * i])
        obs = [make_obs("box", (2.0, 0.1 * i, 0.15), sigma=0.05), make_obs("chair", (1.5, -1.0 + 0.02 * i, 0.4), sigma=0.05)]
        fo = FrameObservations(i * 100_000_000, odom + believed, odom, obs)
        lay.apply(fo, ((0, Assoc.NEW), (1, Assoc.NEW)) if i == 0 else ((0, Assoc.LANDMARK, 0), (1, Assoc.LANDMARK, 1)))
    est = lay.isam.calculateEstimate()
    from gtsam.symbol_shorthand import L, X

    for j in range(lay.size):
        assert np.asarray(est.atPoint2(L(j))).tobytes() == lay.mean[j, :2].tobytes()
    last = est.atPose2(X(lay.live))
    assert np.array([last.x(), last.y(), last.theta()]).tobytes() == lay.last_est.tobytes()


def test_a_hypothesis_stream_is_built_only_when_a_hypothesis_is_sampled():
    m = SemanticMap(MapConfig(particles=1, bounds=(-5, -5, 5, 5)), np.random.default_rng(0))
    p = m.particles[0]
    anns = [Annotation("relation", "ball", "inside", "box")]
    calls = []

    def stream():
        calls.append(1)
        return np.random.default_rng(7)

    assert hyp.ensure(p, anns, m.grid, m.config, stream, lambda: 0.0) == 1  # one annotation: a new box, the ball in it
    assert len(calls) == 1 and len(p.predicted) == 2
    lazy = [(q.cls, q.mean.tobytes(), q.parent) for q in p.predicted]
    assert hyp.ensure(p, anns, m.grid, m.config, stream, lambda: 0.0) == 0  # satisfied: no stream built
    assert len(calls) == 1
    q = SemanticMap(MapConfig(particles=1, bounds=(-5, -5, 5, 5)), np.random.default_rng(0)).particles[0]
    hyp.ensure(q, anns, m.grid, m.config, np.random.default_rng(7), 0.0)  # the same stream, given at once
    assert [(h.cls, h.mean.tobytes(), h.parent) for h in q.predicted] == lazy
    assert {CLASS_NAMES[h.cls] for h in q.predicted} == {"box", "ball"}
