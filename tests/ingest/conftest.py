from __future__ import annotations

import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # the synth helper module

FIXTURES = HERE.parents[1] / ".." / "shared" / "fixtures" / "thirdparty"


@pytest.fixture(scope="session")
def thirdparty() -> Path:
    if not FIXTURES.is_dir():
        pytest.skip(f"third-party fixtures not found at {FIXTURES} (they live in ../shared/fixtures)")
    return FIXTURES.resolve()


@pytest.fixture(scope="session")
def logs(tmp_path_factory) -> dict[str, Path]:
    """The synthetic Husky run in every input format (written once per session)."""
    import synth
    from toolkit.sim.world import load_world

    d = tmp_path_factory.mktemp("logs")
    world = load_world("indoor-controlled").raw
    out = {
        "ros1": synth.write_ros1(d / "plain.bag", world=world)[0],
        "ros1_lz4": synth.write_ros1(d / "lz4.bag", compression="lz4")[0],
        "ros1_bz2": synth.write_ros1(d / "bz2.bag", compression="bz2")[0],
        "ros2_sqlite3": synth.write_ros2(d / "r2_sqlite3", storage="sqlite3"),
        "ros2_mcap": synth.write_ros2(d / "r2_mcap", storage="mcap"),
        "mcap_ros1": synth.write_mcap(d / "ros1.mcap", ros=1),
        "mcap_ros2": synth.write_mcap(d / "ros2.mcap", ros=2),
    }
    return out
