"""Shared fixtures for the simulator tests: one short recording per format, made once per session."""

from __future__ import annotations

import pytest

from toolkit.sim.record import record_run
from toolkit.sim.world import load_world

# 1.23 s of the indoor route at 160x120: enough for rates and TF checks, fast to write and read
SHORT = dict(seed=3, width=160, height=120, duration_s=1.23, quiet=True)


@pytest.fixture(scope="session")
def short():
    return dict(SHORT)


@pytest.fixture(scope="session")
def indoor():
    return load_world("indoor-controlled")


@pytest.fixture(scope="session")
def outdoor():
    return load_world("outdoor-exploratory")


@pytest.fixture(scope="session")
def recordings(tmp_path_factory, indoor):
    """{format: (path, summary)} for ros1, ros2-mcap and mcap recordings of the same short run."""
    d = tmp_path_factory.mktemp("rec")
    out = {}
    for fmt, name in (("ros1", "run.bag"), ("ros2-mcap", "run_ros2"), ("mcap", "run.mcap")):
        path = d / name
        out[fmt] = (path, record_run(indoor, path, fmt=fmt, **SHORT))
    return out
