"""Helpers shared by the annotation tool's tests (imported by conftest.py and the test modules)."""

from __future__ import annotations

import os
import shutil
import socket
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
# the models the proposals come from: the committed ones unless a developer points elsewhere
MODELS = Path(os.environ.get("APTK_ANNOTATE_TEST_MODELS", REPO / "models" / "nlu"))
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
INSTRUCTIONS = [
    "get the ball",
    "retrieve the ball inside the box",
    "go to the crackers box",
    "pick up the can on the table",
    "could you please retrieve the ball that is inside the box",
    "fetch the apple in the bucket",
]


def make_workspace(root: Path):
    """A temporary copy of the bundled corpus (never the real corpus/ folder)."""
    from toolkit.annotate.store import Workspace

    corpus = root / "corpus"
    corpus.mkdir(parents=True)
    shutil.copytree(REPO / "corpus" / "base", corpus / "base")
    return Workspace.open(corpus)


def auth(token: str) -> dict:
    return {"Authorization": f"Bearer {token}"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LiveServer:
    """The app on uvicorn in a thread, on a free loopback port."""

    def __init__(self, ws, port: int) -> None:
        import uvicorn

        from toolkit.annotate.server import allowed_hosts_for, create_app

        self.ws = ws
        self.port = port
        self.url = f"http://127.0.0.1:{port}"
        app = create_app(ws, MODELS, allowed_hosts=allowed_hosts_for("127.0.0.1", port))
        self.server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning", access_log=False))
        self.thread = threading.Thread(target=self.server.run, daemon=True)

    def __enter__(self):
        self.thread.start()
        t0 = time.time()
        while not self.server.started:
            if time.time() - t0 > 20:
                raise RuntimeError("uvicorn did not start")
            time.sleep(0.05)
        return self

    def __exit__(self, *exc):
        self.server.should_exit = True
        self.thread.join(10)
