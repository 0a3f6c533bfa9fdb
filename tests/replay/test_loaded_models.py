"""Models loaded once for many episodes (``LoadedModels``): the same models, and the same episodes."""

import tempfile
from pathlib import Path

import pytest

from toolkit.config import RunConfig
from toolkit.replay.closed_loop import LoadedModels, run_closed_loop
from toolkit.sweep.keys import models_version


def test_a_snapshot_is_hashed_like_the_model_folders_and_left_behind_only_as_open_sessions(monkeypatch, tmp_path):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    m = LoadedModels.load()
    assert m.version == models_version()
    assert list(Path(tmp_path).iterdir()) == []  # the snapshot's files are gone
    for name in m.bank.names:
        assert m.bank.get(name)._session is not None  # every session opened from the snapshot
    assert m.grounder.ground("retrieve the ball inside the box").detectors


@pytest.mark.slow
def test_an_episode_on_loaded_models_is_the_episode_on_fresh_ones():
    from toolkit.sim.world import load_world

    world = load_world("indoor-controlled")
    cfg = RunConfig(mode="ap", particles=3, seed=0, compute="husky-2019", max_cycles=12)
    fresh = run_closed_loop(world, cfg)
    models = LoadedModels.load()
    for _ in range(2):  # and again: nothing carries over from one episode to the next
        shared = run_closed_loop(world, cfg, pipeline_factory=models.pipeline_factory())
        assert shared.trajectory == fresh.trajectory
        t_shared = dict(shared.entry["table1"], behavior_inference_s_per_world=None)
        t_fresh = dict(fresh.entry["table1"], behavior_inference_s_per_world=None)
        assert t_shared == t_fresh
