"""Common random numbers: each random decision of the map has its own seeded stream, so one extra
detection (EP runs more detectors) changes the draws of that detection only, not every later one."""

import numpy as np

from toolkit.mapping import MapConfig, SemanticMap
from toolkit.mapping.streams import DecisionStreams, SequentialStreams
from toolkit.messages import Annotation

from maphelpers import make_frame, make_obs

INSIDE = [Annotation("exists", "box"), Annotation("exists", "ball"), Annotation("relation", "ball", "inside", "box")]


def test_a_decision_stream_depends_on_its_key_only():
    s = DecisionStreams(7)
    assert s.uniform("associate", 3, 1, 0, 5, 0) == DecisionStreams(7).uniform("associate", 3, 1, 0, 5, 0)
    assert s.uniform("associate", 3, 1, 0, 5, 0) != s.uniform("associate", 3, 1, 0, 5, 1)
    assert s.uniform("associate", 3, 1, 0, 5, 0) != DecisionStreams(8).uniform("associate", 3, 1, 0, 5, 0)
    u = [s.uniform("resample", k, 1) for k in range(2000)]
    assert 0.0 <= min(u) and max(u) < 1.0 and abs(np.mean(u) - 0.5) < 0.03
    a, b = s.rng("hypothesis", 1, 2, 3).random(4), s.rng("hypothesis", 1, 2, 3).random(4)
    assert np.array_equal(a, b)
    rng = np.random.default_rng(0)
    seq = SequentialStreams(rng)
    assert seq.rng("hypothesis", 1) is rng  # the plain single generator, keys ignored


def _ball_hypotheses(streams, extra_mug: bool, frames: int = 4):
    m = SemanticMap(MapConfig(particles=20, bounds=(-5, -5, 5, 5)), np.random.default_rng(0), streams=streams)
    m.annotate(INSIDE)
    for k in range(frames):
        obs = [make_obs("box", (3.5, 1.0 + 0.01 * k, 0.175), extent=(0.5, 0.4, 0.35))]
        if extra_mug:  # EP's extra detector sees a mug as well, first in the frame (highest score)
            obs.insert(0, make_obs("mug", (2.0, -2.0, 0.05), score=0.95))
        m.observe(make_frame(0, 0, 0, k * 200_000_000, depth=0.0), obs, {"box", "ball"} | ({"mug"} if extra_mug else set()))
    return sorted(tuple(np.round(o.position, 6)) for h in m.hypotheses() for o in h.objects
                  if o.class_name == "ball" and o.is_predicted)


def test_an_extra_detection_leaves_the_other_decisions_alone_with_decision_streams():
    same = _ball_hypotheses(DecisionStreams(0), False) == _ball_hypotheses(DecisionStreams(0), True)
    assert same
    # one shared generator: the mug's draws shift everything after them
    shifted = _ball_hypotheses(SequentialStreams(np.random.default_rng(0)), False) != \
        _ball_hypotheses(SequentialStreams(np.random.default_rng(0)), True)
    assert shifted


def test_a_decision_draw_is_numpys_seed_sequence_bit_for_bit():
    """``DecisionStreams.uniform`` mixes the key in Python, keeping the pool after the key's leading part:
    its draws must be those of ``SeedSequence(seed, spawn_key=(kind, *key))`` exactly, whatever the order of
    the draws, the size of the seed and key words (several 32-bit words each) or the prefixes kept."""
    from toolkit.mapping.streams import KINDS

    def numpy_draw(seed, kind, key):
        s = np.random.SeedSequence(seed, spawn_key=(KINDS[kind],) + key).generate_state(1, np.uint64)[0]
        return float(int(s) >> 11) / float(1 << 53)

    rng = np.random.default_rng(11)
    values = [0, 1, 3, 255, 2**31, 2**32 - 1, 2**32, 2**40 + 1, 2**64 + 7]
    for seed in [0, 1, 7, 2**32 + 5, 2**70 + 3, 2**130 + 11, int(rng.integers(0, 2**63))]:
        s = DecisionStreams(seed)
        s.PREFIXES_KEPT = 8  # the kept pools are dropped and rebuilt along the way
        keys = [(str(rng.choice(list(KINDS))), tuple(int(v) for v in rng.choice(values, size=rng.integers(0, 7)))) for _ in range(60)]
        keys += [("associate", (5, 2, i, c, o)) for i in range(3) for c in range(2) for o in range(2)]  # shared prefixes
        for kind, key in keys + keys[::-1]:
            assert s.uniform(kind, *key).hex() == numpy_draw(seed, kind, key).hex(), (seed, kind, key)
