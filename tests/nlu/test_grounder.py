from dataclasses import replace

from toolkit.messages import Annotation, WorldHypothesis, WorldObject, WorldRelation
from toolkit.transforms import Transform


def test_paper_commands(grounder, kitchen):
    g = grounder.ground("retrieve the ball inside the box")
    assert g.detectors == ("ball", "box")
    assert set(g.annotations) == {Annotation("exists", "ball"), Annotation("exists", "box"), Annotation("relation", "ball", "inside", "box")}
    assert g.parse.startswith("(S (VP (VB retrieve) (NP (NP")
    bs = grounder.behaviors(g, kitchen)
    assert (bs[0].type, bs[0].target) == ("retrieve", "ball_1")  # the ball in the far box, not the loose ball_2
    assert bs[0].goal is None and 0.0 <= bs[-1].probability <= bs[0].probability <= 1.0
    g = grounder.ground("pick up the crackers box inside the box")
    assert g.detectors == ("box", "crackers_box")
    assert Annotation("relation", "crackers_box", "inside", "box") in g.annotations
    assert (grounder.behaviors(g, kitchen)[0].type, grounder.behaviors(g, kitchen)[0].target) == ("pickup", "crackers_box_1")
    g = grounder.ground("go to the crackers box")
    assert g.detectors == ("crackers_box",) and g.annotations == (Annotation("exists", "crackers_box"),)
    b = grounder.behaviors(g, kitchen)[0]
    assert (b.type, b.target, b.target_class) == ("navigate", "crackers_box_2", "crackers_box")


def _world(objs, rels=()):
    return WorldHypothesis(tuple(objs), tuple(WorldRelation(*r) for r in rels), 1.0, Transform())


def test_prefers_ball_inside_a_box_then_a_hypothesized_one(grounder):
    g = grounder.ground("retrieve the ball inside the box")
    loose = WorldObject("ball_loose", "ball", (1.5, 0.3, 0.06), (0.12, 0.12, 0.12))
    near_box = WorldObject("box_near", "box", (2.0, -1.0, 0.175), (0.5, 0.4, 0.35))
    far_box = WorldObject("box_far", "box", (6.0, 2.0, 0.175), (0.5, 0.4, 0.35))
    inner = WorldObject("ball_in", "ball", (6.0, 2.0, 0.08), (0.12, 0.12, 0.12))
    seen = _world([loose, near_box, far_box, inner], [("ball_in", "inside", "box_far")])
    b = grounder.behaviors(g, seen)[0]
    assert (b.type, b.target, b.target_is_predicted) == ("retrieve", "ball_in", False)
    # nothing seen inside a box; the map hypothesizes a ball inside an (unseen) box
    hyp_box = replace(far_box, id="box_h", is_predicted=True)
    hyp_ball = replace(inner, id="ball_h", is_predicted=True)
    w = _world([loose, near_box, hyp_box, hyp_ball], [("ball_h", "inside", "box_h")])
    b = grounder.behaviors(g, w)[0]
    assert (b.target, b.target_is_predicted) == ("ball_h", True)
    # with no ball in any box at all, the loose ball is still the best guess, with a lower probability
    w = _world([loose, near_box])
    bs = grounder.behaviors(g, w)
    assert bs[0].target == "ball_loose"
    assert bs[0].probability < grounder.behaviors(grounder.ground("retrieve the ball inside the box"), seen)[0].probability


def test_tree_input_and_distribution(grounder, kitchen):
    tree = "(S (VP (VB go) (PP (TO to) (NP (DT the) (NN box)))))"
    g = grounder.ground(tree=tree)
    assert g.parse == tree and g.detectors == ("box",)
    bs = grounder.behaviors(g, kitchen)
    assert bs[0].type == "navigate" and bs[0].target == "box_1"  # the nearest box
    ps = [b.probability for b in bs]
    assert ps == sorted(ps, reverse=True) and sum(ps) <= 1.0 + 1e-9


def test_unknown_words_answer_with_lower_probability(grounder, kitchen):
    known = grounder.ground("fetch the ball near the table")
    g = grounder.ground("fetch the ball near the gizmo")
    assert any("gizmo" in w for w in g.warnings)
    assert "ball" in g.detectors
    assert g.detector_probability < known.detector_probability
    bs = grounder.behaviors(g, kitchen)
    assert bs and bs[0].target.startswith("ball")


def test_unparseable_text_never_raises(grounder, kitchen):
    g = grounder.ground("box the ball table go")
    assert any("chunks" in w for w in g.warnings)
    assert g.parse.startswith("(S (VP")
    grounder.behaviors(g, kitchen)  # answers something (or nothing), without an exception
    assert grounder.behaviors(g, WorldHypothesis(())) == []


def test_bundled_world_tasks(grounder):
    import pytest

    from toolkit.sim.world import bundled_worlds, load_world

    names = bundled_worlds()
    if not names:
        pytest.skip("no bundled simulator worlds yet")
    checked = 0
    for n in names:
        w = load_world(n)
        for t in w.tasks:
            b = grounder.behaviors(grounder.ground(t.text), w.to_hypothesis())[0]
            assert (b.type, b.target) == (t.behavior, t.target), (n, t.text)
            checked += 1
    assert checked


def test_free_form_requests(grounder, kitchen):
    # styles the corpus grew to cover; the held-out benchmark (bench/nlu_freeform.py) tries unseen ones
    g = grounder.ground("could you please fetch the apple that is in the bucket for me")
    assert g.detectors == ("bucket", "apple") or set(g.detectors) == {"apple", "bucket"}
    assert Annotation("relation", "apple", "inside", "bucket") in g.annotations
    b = grounder.behaviors(g, kitchen)[0]
    assert (b.type, b.target) == ("retrieve", "apple_1")
    g = grounder.ground("go and grab the book resting on the chair")
    assert Annotation("relation", "book", "on", "chair") in g.annotations
    assert grounder.behaviors(g, kitchen)[0].type == "pickup"


def test_never_empty_when_a_class_is_named(grounder, kitchen):
    # no grammar reading covers these: the chunk backoff still names the classes and relations
    for text in ("hey there robot i really want that ball over there inside the box", "ball box", "the mug, on the table, grab it"):
        g = grounder.ground(text)
        assert g.detectors, text
    g = grounder.ground("hey there robot i really want that ball over there inside the box")
    assert {"ball", "box"} <= set(g.detectors)
    assert Annotation("relation", "ball", "inside", "box") in g.annotations
    assert g.confidence < 1.0


def test_behaviors_remembered_per_world_signature_match_fresh_inference(grounder, kitchen):
    """The grounder remembers behaviors per grounding and world signature (objects, relation matrices, distance order):
    over worlds jittered in positions and robot pose, what it answers from memory is what a fresh
    grounding infers; a robot that moves so the nearest box changes gets a new answer, not the old one."""
    import numpy as np

    rng = np.random.default_rng(3)
    texts = ["retrieve the ball inside the box", "go to the box", "go to the box left of the table"]
    remembered = {t: grounder.ground(t) for t in texts}
    hits = 0
    for k in range(60):
        objs = tuple(replace(o, position=tuple(np.asarray(o.position) + np.r_[rng.normal(0, 0.3, 2), 0.0]))
                     for o in kitchen.objects)
        yaw = rng.uniform(-np.pi, np.pi) if k % 3 else 0.0
        pose = Transform((float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2)), 0.0), (0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)))
        w = replace(kitchen, objects=objs if k % 2 else kitchen.objects, robot_pose=pose if k % 4 else kitchen.robot_pose)
        for t in texts:
            g = remembered[t]
            before = grounder.remembered_worlds(g)
            got = grounder.behaviors(g, w)
            hits += grounder.remembered_worlds(g) == before
            assert got == grounder.infer_behaviors(g, w), (t, k)  # what inference without memory gives
    assert hits > 0  # worlds that differ only where the model does not look were answered from memory

    g = grounder.ground("go to the box")
    boxes = [o for o in kitchen.objects if o.class_name == "box"]
    assert len(boxes) >= 2
    at = [Transform((b.position[0] + 0.5, b.position[1], 0.0)) for b in boxes[:2]]
    near = [grounder.behaviors(g, replace(kitchen, robot_pose=p))[0].target for p in at]
    assert near == [b.id for b in boxes[:2]]  # the nearest box, wherever the robot stands


def test_behavior_memory_is_bounded(kitchen):
    """What the grounder remembers is bounded per grounding and in groundings: a long live run that
    instructs task after task does not grow it."""
    import numpy as np

    from toolkit.nlu.grounder import MEMO_GROUNDINGS, MEMO_WORLDS, Grounder
    from toolkit.transforms import Transform

    gr = Grounder.load()
    first = gr.ground("go to the box")
    for x in np.linspace(-3, 3, MEMO_WORLDS + 40):  # more distinct worlds than it keeps
        for y in (-2.0, 2.0):
            gr.behaviors(first, replace(kitchen, robot_pose=Transform((float(x), y, 0.0))))
    assert 0 < gr.remembered_worlds(first) <= MEMO_WORLDS
    texts = ["go to the chair", "go to the table", "retrieve the ball inside the box", "pick up the ball", "go to the ball"]
    for t in texts[:MEMO_GROUNDINGS]:
        gr.behaviors(gr.ground(t), kitchen)
    assert gr.remembered_worlds(first) == 0  # the oldest grounding was let go
    assert gr.remembered_worlds(gr.ground(texts[MEMO_GROUNDINGS - 1])) == 1
