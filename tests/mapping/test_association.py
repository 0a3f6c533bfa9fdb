import numpy as np

from toolkit.mapping import MapConfig, SemanticMap

from maphelpers import make_frame, make_obs

CLASSES = {"box", "mug", "ball", "chair"}


def run(m, frames):
    for f, obs in frames:
        m.predict(f.base_pose, f.stamp_ns)
        m.observe(f, obs, CLASSES)


def test_repeated_detections_associate_to_one_landmark_per_object():
    m = SemanticMap(MapConfig(particles=20, bounds=(-5, -5, 5, 5)), np.random.default_rng(0))
    rng = np.random.default_rng(1)
    truth = {"box": (2.0, 0.5, 0.17), "mug": (2.5, -0.6, 0.05)}
    for t in range(10):
        f = make_frame(0.05 * t, 0.0, 0.0, t * 10**8)
        obs = [make_obs(c, np.add(p, rng.normal(0, 0.02, 3))) for c, p in truth.items()]
        run(m, [(f, obs)])
    for h in m.hypotheses():
        seen = [o for o in h.objects if not o.is_predicted]
        assert sorted(o.class_name for o in seen) == ["box", "mug"]
        for o in seen:
            assert np.linalg.norm(np.subtract(o.position, truth[o.class_name])) < 0.05
    # unambiguous associations: particles share metric layers (copy on write), so a frame costs one
    # iSAM2 update per distinct history, not one per particle (a rare clutter draw makes a second)
    assert m.last_stats["layers"] <= 3
    assert m.last_stats["isam_updates"] <= m.last_stats["layers"]


def test_far_detection_makes_a_new_object_and_gating_rejects_it_from_the_old():
    m = SemanticMap(MapConfig(particles=10, bounds=(-5, -5, 5, 5)), np.random.default_rng(0))
    run(m, [(make_frame(0, 0, 0, 0), [make_obs("box", (2.0, 0.0, 0.17))])])
    run(m, [(make_frame(0, 0, 0, 10**8), [make_obs("box", (2.0, 1.5, 0.17))])])
    for h in m.hypotheses():
        boxes = [o for o in h.objects if o.class_name == "box"]
        assert len(boxes) == 2


def test_class_dirichlet_keeps_a_different_class_at_the_same_place_apart():
    m = SemanticMap(MapConfig(particles=10, bounds=(-5, -5, 5, 5)), np.random.default_rng(0))
    for t in range(5):
        run(m, [(make_frame(0, 0, 0, t * 10**8), [make_obs("box", (2.0, 0.0, 0.17))])])
    run(m, [(make_frame(0, 0, 0, 6 * 10**8), [make_obs("mug", (2.05, 0.0, 0.17))])])
    n_objects = [sum(not o.is_predicted for o in h.objects) for h in m.hypotheses()]
    assert np.mean(n_objects) > 1.5  # most particles: a new mug, not the box re-labelled
    h = m.best()
    box = next(o for o in h.objects if o.class_name == "box")
    assert box.class_probability > 0.9


def test_unmapped_classes_are_ignored():
    m = SemanticMap(MapConfig(particles=5, bounds=(-5, -5, 5, 5)), np.random.default_rng(0))
    f = make_frame(0, 0, 0, 0)
    m.observe(f, [make_obs("box", (2.0, 0.0, 0.17)), make_obs("chair", (2.0, 1.0, 0.4))], {"box"})
    assert {o.class_name for o in m.best().objects} == {"box"}


def test_same_seed_same_map():
    def build(seed):
        m = SemanticMap(MapConfig(particles=10, bounds=(-5, -5, 5, 5)), np.random.default_rng(seed))
        rng = np.random.default_rng(3)
        for t in range(6):
            f = make_frame(0.1 * t, 0, 0, t * 10**8)
            obs = [make_obs("box", np.add((2.0, 0.3, 0.17), rng.normal(0, 0.2, 3)), score=0.5)]
            run(m, [(f, obs)])
        return [(h.weight, tuple((o.class_name, o.position) for o in h.objects)) for h in m.hypotheses()]

    assert build(7) == build(7)


def test_one_object_split_into_two_detections_is_one_object():
    m = SemanticMap(MapConfig(particles=5, bounds=(-5, -5, 5, 5)), np.random.default_rng(0))
    f = make_frame(0, 0, 0, 0)
    split = [make_obs("box", (2.0, 0.0, 0.17), extent=(0.5, 0.4, 0.35)), make_obs("box", (2.1, 0.05, 0.15), score=0.6, extent=(0.3, 0.4, 0.3)),
             make_obs("box", (2.0, 1.2, 0.17), extent=(0.5, 0.4, 0.35))]
    m.observe(f, split, {"box"})
    assert all(sum(o.class_name == "box" for o in h.objects if not o.is_predicted) == 2 for h in m.hypotheses())
