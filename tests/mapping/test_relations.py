"""Geometric relations (inside, on, near) between mapped objects: the vectorized pairs match the rule
they implement, pair by pair and in order."""

import numpy as np

from toolkit.classes import CLASS_NAMES, CONTAINERS, SUPPORTS
from toolkit.mapping.relations import NEAR_DISTANCE, ON_TOLERANCE, geometric_relations


def reference(mean, extent, classes):
    """The rule written out pair by pair (what geometric_relations computes)."""
    n = len(mean)
    out, linked = [], set()
    names = [CLASS_NAMES[c] for c in classes]
    for a in range(n):
        for b in range(n):
            if a == b or not np.all(np.abs(mean[a, :2] - mean[b, :2]) <= extent[b, :2] / 2 + 0.02):
                continue
            top_b = mean[b, 2] + extent[b, 2] / 2
            if names[b] in CONTAINERS and mean[a, 2] < top_b and extent[a, 2] < extent[b, 2]:
                out.append((a, "inside", b))
                linked.add((a, b))
            elif names[b] in SUPPORTS and abs(mean[a, 2] - extent[a, 2] / 2 - top_b) < ON_TOLERANCE:
                out.append((a, "on", b))
                linked.add((a, b))
    for a in range(n):
        for b in range(n):
            if (a != b and np.hypot(*(mean[a, :2] - mean[b, :2])) < NEAR_DISTANCE
                    and (a, b) not in linked and (b, a) not in linked):
                out.append((a, "near", b))
    return out


def test_a_ball_in_a_box_and_a_mug_on_a_table():
    c = {n: CLASS_NAMES.index(n) for n in ("ball", "box", "mug", "table")}
    mean = np.array([[1.0, 1.0, 0.08], [1.0, 1.0, 0.15], [3.0, 3.0, 0.77], [3.0, 3.0, 0.36], [1.5, 1.2, 0.05]])
    ext = np.array([[0.15] * 3, [0.6, 0.5, 0.3], [0.1, 0.1, 0.1], [1.0, 0.6, 0.72], [0.1, 0.1, 0.1]])
    cls = np.array([c["ball"], c["box"], c["mug"], c["table"], c["mug"]])
    rels = geometric_relations(mean, ext, cls)
    assert (0, "inside", 1) in rels and (2, "on", 3) in rels
    assert (0, "near", 1) not in rels and (1, "near", 0) not in rels  # linked pairs are not "near" as well
    assert (4, "near", 0) in rels and (0, "near", 4) in rels
    assert geometric_relations(mean[:1], ext[:1], cls[:1]) == []


def test_random_layouts_give_the_pairs_of_the_rule_in_its_order():
    rng = np.random.default_rng(3)
    for _ in range(300):
        n = int(rng.integers(0, 10))
        mean = rng.uniform([-2, -2, 0], [2, 2, 1], size=(n, 3))
        if n:
            mean[:, :2] = np.round(mean[:, :2], 1)  # shared centres: inside / on happen often
        ext = rng.uniform(0.05, 1.0, size=(n, 3))
        cls = rng.integers(0, len(CLASS_NAMES), size=n)
        assert geometric_relations(mean, ext, cls) == reference(mean, ext, cls)
