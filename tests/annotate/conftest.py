"""Fixtures of the annotation tool's tests: a temporary copy of the corpus, users, a queue, the app behind
Starlette's test client, a live uvicorn server on loopback and a real Chromium for the browser tests."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

# --import-mode=importlib leaves test folders off sys.path; the annotate tests share annotate_helpers.py.
sys.path.insert(0, str(Path(__file__).resolve().parent))

from annotate_helpers import CHROMIUM, CHROMIUM_ARGS, INSTRUCTIONS, MODELS, LiveServer, free_port, make_workspace  # noqa: E402


@pytest.fixture(scope="session")
def grounder():
    from toolkit.nlu.grounder import Grounder

    return Grounder.load(MODELS)


@pytest.fixture()
def ws(tmp_path):
    return make_workspace(tmp_path)


@pytest.fixture()
def tokens(ws):
    from toolkit.annotate.users import add_user

    return {"ana": add_user(ws, "ana"), "bob": add_user(ws, "bob"), "rev": add_user(ws, "rev", "reviewer")}


@pytest.fixture()
def queued(ws, grounder):
    from toolkit.annotate.propose import score
    from toolkit.annotate.queue import add_items

    return add_items(ws, [(t, None, "test") for t in INSTRUCTIONS], default_context={"world": "kitchen"},
                     double_share=0.0, scorer=lambda t, c: score(grounder, t, c))


@pytest.fixture()
def client(ws, tokens):
    from starlette.testclient import TestClient

    from toolkit.annotate.server import create_app

    app = create_app(ws, MODELS)
    with TestClient(app, base_url="http://testserver") as c:
        yield c


@pytest.fixture()
def live(ws, tokens, queued):
    with LiveServer(ws, free_port()) as srv:
        yield srv


@pytest.fixture(scope="session")
def browser():
    if not CHROMIUM.is_file():
        pytest.skip("Debian's chromium is not installed (scripts/setup.sh installs it as root)")
    pw_mod = pytest.importorskip("playwright.sync_api")
    pw = pw_mod.sync_playwright().start()
    b = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
    yield b
    b.close()
    pw.stop()
