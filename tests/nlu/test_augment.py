from toolkit.nlu.augment import augment
from toolkit.nlu.build import label
from toolkit.nlu.corpus import context_world


def test_reproducible_by_seed(base_entries):
    sub = base_entries[:20]
    a = [e.to_json() for e in augment(sub, per_entry=4, seed=3)]
    b = [e.to_json() for e in augment(sub, per_entry=4, seed=3)]
    c = [e.to_json() for e in augment(sub, per_entry=4, seed=4)]
    assert a == b
    assert a != c


def test_variants_are_consistent_across_text_tree_and_layers(base_entries):
    data = augment(base_entries[::4], per_entry=4, seed=0)
    variants = [v for v in data if v.origin["kind"] == "augmented"]
    assert len(variants) > 3 * len(base_entries[::4])
    for v in variants:
        assert v.text == v.tree.text()
        assert v.origin["from"] and v.origin["substitutions"]
        root = next(iter(v.groundings["0"]["behavior"]))
        # re-deriving every layer from the variant's own words and world gives the substituted groundings
        assert label(v.tree, context_world(v.context), root, v.id) == v.groundings, v.id


def test_swaps_relabel_the_world(base_entries):
    e = next(x for x in base_entries if x.text == "retrieve the ball inside the box")
    vs = [v for v in augment([e], per_entry=8, seed=0) if "ball" in v.origin.get("substitutions", {})]
    assert vs
    v = vs[0]
    new = v.origin["substitutions"]["ball"]
    w = context_world(v.context)
    assert w.object("ball_1").class_name == new
    assert (new,) in v.groundings["0"]["perception"]
