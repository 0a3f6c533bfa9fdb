"""The stage Protocols: the production stages, the oracle bank and the test stand-ins all satisfy them,
and the core drives stages only through them."""

import re
from pathlib import Path

import numpy as np

from toolkit.classes import CLASS_NAMES
from toolkit.mapping.config import MapConfig
from toolkit.mapping.oracle import TruthBank, TruthLifter
from toolkit.mapping.semantic_map import SemanticMap
from toolkit.perception.lift import Lifter as DepthLifter
from toolkit.pipeline import stages
from toolkit.pipeline.policies import GoalPolicy, NullPolicy
from toolkit.planning.grid import OccupancyGrid
from toolkit.sim.world import parse_world_text

from pipeline_fakes import TINY_WORLD, FakeBank, FakeGrounder, FakeLifter, FakeMap, RuleGrounder, SeeingMap
from pipeline_fakes import TruthLifter as FakeTruthLifter

TOOLKIT = Path(stages.__file__).resolve().parents[1]


def test_production_oracle_and_fake_stages_satisfy_the_protocols():
    world = parse_world_text(TINY_WORLD, "tiny.yaml")
    rng = np.random.default_rng(0)
    cases = [
        (stages.Grounder, [FakeGrounder(), RuleGrounder()]),
        (stages.DetectorBank, [FakeBank(), TruthBank.per_class(CLASS_NAMES)]),
        (stages.Lifter, [FakeLifter(), FakeTruthLifter(world), TruthLifter(world, rng), DepthLifter()]),
        (stages.WorldModel, [FakeMap(), SeeingMap(world), SemanticMap(MapConfig(particles=2))]),
        (stages.Policy, [NullPolicy(), GoalPolicy(OccupancyGrid((0, 0, 4, 4)))]),
    ]
    for proto, impls in cases:
        for impl in impls:
            assert isinstance(impl, proto), f"{type(impl).__name__} is not a {proto.__name__}"
    assert isinstance(FakeGrounder().ground("retrieve the ball inside the box"), stages.Grounding)


def test_the_trained_stages_satisfy_the_protocols():
    import pytest

    from toolkit.perception.bank import DetectorBank
    from toolkit.resources import DETECTORS_DIR, NLU_MODELS_DIR

    if not (DETECTORS_DIR / "bank.yaml").is_file() or not (NLU_MODELS_DIR / "behavior.json").is_file():
        pytest.skip("trained models not built (models/detectors, models/nlu)")
    from toolkit.nlu.grounder import Grounder

    bank = DetectorBank.load()
    g = Grounder.load()
    assert isinstance(bank, stages.DetectorBank) and isinstance(g, stages.Grounder)
    assert isinstance(g.ground("retrieve the ball inside the box"), stages.Grounding)
    bank.close()


def test_the_core_and_replay_call_stages_without_probing_them():
    sources = sorted((TOOLKIT / "pipeline").glob("*.py")) + [TOOLKIT / "replay" / "open_loop.py"]
    for path in sources:
        hits = [i + 1 for i, line in enumerate(path.read_text().splitlines()) if re.search(r"\b(getattr|hasattr)\(", line)]
        assert not hits, f"{path.name} probes stages at lines {hits}"
