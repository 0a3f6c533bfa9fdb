from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
FIXTURES = REPO / ".." / "shared" / "fixtures"
H2SL_DIR = FIXTURES / "h2sl" / "example_corpus"
H2SL_MANIPULATION_DIR = FIXTURES / "h2sl" / "manipulation_corpus"


@pytest.fixture(scope="session")
def base_entries():
    from toolkit.nlu.corpus import load_corpus

    return load_corpus()


@pytest.fixture(scope="session")
def grounder():
    from toolkit.nlu.grounder import Grounder

    return Grounder.load()


@pytest.fixture(scope="session")
def kitchen():
    from toolkit.nlu.corpus import Context, context_world

    return context_world(Context("kitchen"))


@pytest.fixture
def h2sl_dir():
    if not H2SL_DIR.is_dir():
        pytest.skip(f"h2sl fixture corpus not found at {H2SL_DIR} (shared fixtures absent)")
    return H2SL_DIR


@pytest.fixture
def h2sl_manipulation_dir():
    if not H2SL_MANIPULATION_DIR.is_dir():
        pytest.skip(f"h2sl manipulation corpus not found at {H2SL_MANIPULATION_DIR} (shared fixtures absent)")
    return H2SL_MANIPULATION_DIR
