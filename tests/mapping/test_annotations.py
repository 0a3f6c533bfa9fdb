import numpy as np

from toolkit.classes import BY_NAME
from toolkit.messages import Annotation
from toolkit.mapping import MapConfig, SemanticMap

from maphelpers import make_frame, make_obs

INSIDE = [Annotation("exists", "box"), Annotation("exists", "ball"), Annotation("relation", "ball", "inside", "box")]


def _seen_box_map(n=60, seed=0):
    m = SemanticMap(MapConfig(particles=n, bounds=(-5, -5, 5, 5)), np.random.default_rng(seed))
    # the box is far enough that its inside is hidden by its walls: not yet looked into
    m.observe(make_frame(0, 0, 0, 0, depth=0.0), [make_obs("box", (3.5, 0.0, 0.175), extent=(0.5, 0.4, 0.35))], {"box", "ball"})
    return m


def test_inside_annotation_samples_existing_and_new_containers():
    m = _seen_box_map()
    m.annotate(INSIDE)
    in_seen, in_new = 0, 0
    for h in m.hypotheses():
        balls = [o for o in h.objects if o.class_name == "ball"]
        assert len(balls) == 1 and balls[0].is_predicted
        rel = next(r for r in h.relations if r.subject == balls[0].id)
        assert rel.relation == "inside"
        ref = h.object(rel.reference)
        assert ref.class_name == "box"
        assert np.allclose(balls[0].position[:2], ref.position[:2])
        # the ball sits on the box's floor
        assert abs(balls[0].position[2] - (ref.position[2] - ref.size[2] / 2 + 0.02 + BY_NAME["ball"].size[2] / 2)) < 1e-6
        if ref.is_predicted:
            in_new += 1
            xmin, ymin, xmax, ymax = m.config.bounds
            assert xmin <= ref.position[0] <= xmax and ymin <= ref.position[1] <= ymax
        else:
            in_seen += 1
    assert in_seen > 5 and in_new > 5  # different particles, different hypotheses


def test_new_containers_go_to_unexplored_cells():
    m = _seen_box_map()
    m.annotate(INSIDE)
    g = m.grid
    assert 0.0 < g.unexplored_fraction() < 1.0
    for p in m.particles:
        for q in p.predicted:
            if q.class_name == "box":
                ij = np.argmin(np.linalg.norm(g.centres[:, :2] - q.mean[:2], axis=1))
                assert not g.observed[ij]


def test_confirmed_hypothesis_becomes_seen_and_keeps_its_contents():
    m = SemanticMap(MapConfig(particles=1, bounds=(-5, -5, 5, 5)), np.random.default_rng(0))
    m.annotate([Annotation("relation", "ball", "inside", "box")])
    p = m.particles[0]
    box = next(q for q in p.predicted if q.class_name == "box")
    box.mean = np.array([3.9, 0.3, 0.175])
    p.follow_parents(m.config.slot_sigma_xy)
    m.observe(make_frame(0, 0, 0, 0, depth=0.0), [make_obs("box", (3.5, 0.0, 0.175), extent=(0.5, 0.4, 0.35))], {"box"})
    h = m.best()
    boxes = [o for o in h.objects if o.class_name == "box"]
    assert len(boxes) == 1 and not boxes[0].is_predicted  # the hypothesis became the seen box
    ball = next(o for o in h.objects if o.class_name == "ball")
    assert ball.is_predicted
    assert np.linalg.norm(np.subtract(ball.position[:2], boxes[0].position[:2])) < 1e-6  # it moved with the box
    assert any(r.subject == ball.id and r.reference == boxes[0].id and r.relation == "inside" for r in h.relations)


def test_annotations_satisfied_by_seen_objects_need_no_hypothesis():
    m = SemanticMap(MapConfig(particles=4, bounds=(-5, -5, 5, 5)), np.random.default_rng(0))
    f = make_frame(0, 0, 0, 0, depth=0.0)
    m.observe(f, [make_obs("box", (3.5, 0.0, 0.175), extent=(0.5, 0.4, 0.35)), make_obs("ball", (3.5, 0.05, 0.08), extent=(0.12, 0.12, 0.12))],
              {"box", "ball"})
    m.annotate(INSIDE)
    assert all(not o.is_predicted for h in m.hypotheses() for o in h.objects)


def test_bad_annotations_are_reported_not_mapped():
    m = SemanticMap(MapConfig(particles=2), np.random.default_rng(0))
    m.annotate([Annotation("exists", "unicorn"), Annotation("relation", "ball", "inside", "chair")])
    assert len(m.warnings) == 2 and not m.annotations
