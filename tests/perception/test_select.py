"""Weighted set cover: the cheapest detectors that cover the classes, exact, deterministic."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import pytest

from toolkit.perception.select import Selection, cover, select_detectors


@dataclass
class D:
    name: str
    classes: tuple[str, ...]
    cost_s: float


BANK = [
    D("ball", ("ball",), 0.003),
    D("box", ("box",), 0.003),
    D("mug", ("mug",), 0.003),
    D("bowl", ("bowl",), 0.003),
    D("general", ("ball", "mug", "bowl", "chair"), 0.004),
]


def brute_force(dets, need):
    need = set(need) & {c for d in dets for c in d.classes}
    best = None
    for k in range(len(dets) + 1):
        for combo in itertools.combinations(dets, k):
            if need <= {c for d in combo for c in d.classes}:
                cost = sum(d.cost_s for d in combo)
                if best is None or cost < best - 1e-12:
                    best = cost
    return best


def test_single_class_detectors_for_ball_and_box():
    s = cover(BANK, ["ball", "box"])
    assert s.detectors == ("ball", "box")
    assert s.covered == {"ball", "box"} and not s.uncovered
    assert s.cost_s == pytest.approx(0.006)


def test_general_detector_wins_when_it_covers_more_for_less():
    s = cover(BANK, ["ball", "mug", "bowl"])
    assert s.detectors == ("general",)
    assert s.cost_s == pytest.approx(0.004)


def test_uncovered_classes_are_reported():
    s = cover(BANK, ["ball", "drill", "laptop"])
    assert s.detectors == ("ball",)
    assert s.uncovered == {"drill", "laptop"}
    assert s.covered == {"ball"}


def test_empty_request_selects_nothing():
    assert cover(BANK, []) == Selection((), frozenset(), frozenset(), 0.0)


def test_covered_lists_only_requested_classes():
    s = cover(BANK, ["chair"])
    assert s.detectors == ("general",) and s.covered == {"chair"}


def test_tie_prefers_fewer_detectors_then_bank_order():
    dets = [D("a", ("x",), 1.0), D("b", ("y",), 1.0), D("ab", ("x", "y"), 2.0)]
    assert cover(dets, ["x", "y"]).detectors == ("ab",)
    dets = [D("p", ("x",), 1.0), D("q", ("x",), 1.0)]
    assert cover(dets, ["x"]).detectors == ("p",)


def test_matches_brute_force_on_random_banks():
    rng = np.random.default_rng(7)
    classes = [f"c{i}" for i in range(8)]
    for trial in range(60):
        dets = []
        for j in range(int(rng.integers(3, 9))):
            k = int(rng.integers(1, 4))
            cl = tuple(sorted(rng.choice(classes, k, replace=False)))
            dets.append(D(f"d{j}", cl, float(rng.integers(1, 10))))
        need = list(rng.choice(classes, int(rng.integers(1, 6)), replace=False))
        s = cover(dets, need)
        assert s.cost_s == pytest.approx(brute_force(dets, need)), (trial, dets, need)
        got = {c for d in dets if d.name in s.detectors for c in d.classes}
        assert set(need) - s.uncovered <= got


class Bank:
    detectors = BANK

    def __init__(self, recall=None):
        self.recall = recall or {}  # (detector, class) -> measured recall

    def detection_probability(self, names):
        return {c: r for (n, c), r in self.recall.items() if n in names}


def test_select_detectors_uses_the_bank_detectors():
    assert select_detectors(Bank(), ["box"]).detectors == ("box",)
    assert select_detectors(Bank(), ["ball", "mug", "bowl"]).detectors == ("general",)  # no recall measured


def test_a_detector_that_rarely_finds_a_class_does_not_cover_it():
    bank = Bank({("general", "mug"): 0.16, ("general", "ball"): 0.7, ("mug", "mug"): 0.9})
    s = select_detectors(bank, ["ball", "mug", "bowl"])
    assert s.detectors == ("mug", "general") and s.covered == {"ball", "mug", "bowl"}
    assert select_detectors(bank, ["ball", "mug", "bowl"], min_recall=0.1).detectors == ("general",)
    # a class only a weak detector lists is still covered by it
    weak = Bank({("general", "chair"): 0.2})
    assert select_detectors(weak, ["chair"]).detectors == ("general",)
