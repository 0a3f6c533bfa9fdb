"""Fixtures for the reliability tests: one short real recording in each log format and a dataset
ingested from the ROS 1 bag (small images, so the session stays fast)."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # reliability_helpers


@pytest.fixture(scope="session")
def logs(tmp_path_factory) -> dict[str, Path]:
    from toolkit.sim.record import record_run
    from toolkit.sim.world import load_world

    d = tmp_path_factory.mktemp("logs")
    world = load_world("indoor-controlled")
    out = {}
    for fmt, name in (("ros1", "run.bag"), ("mcap", "run.mcap"), ("ros2-mcap", "r2")):
        # ~10 camera frames of 80x60; small chunks so a damaged one leaves others to salvage
        record_run(world, d / name, fmt=fmt, width=80, height=60, duration_s=2.0, camera_hz=5.0, lidar_hz=10.0,
                   odom_hz=20.0, quiet=True)
        out[fmt] = d / name
    return out


@pytest.fixture(scope="session")
def dataset(logs, tmp_path_factory) -> Path:
    from toolkit.ingest.core import IngestOptions, ingest

    d = tmp_path_factory.mktemp("ds") / "ds"
    ingest([logs["ros1"]], d, IngestOptions(quiet=True, workers=1))
    return d


@pytest.fixture
def ds_copy(dataset, tmp_path) -> Path:
    d = tmp_path / "ds"
    shutil.copytree(dataset, d)
    return d
