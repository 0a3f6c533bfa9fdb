"""Retraining from the tool: `aptk nlu train` in a background process over base + approved examples,
the new models loaded when complete, cross-validated figures before and after; a failed or stopped
training leaves the models in use and the model folder whole."""

from __future__ import annotations

import hashlib
import json
import shutil
import time

import pytest

from annotate_helpers import MODELS, REPO, auth, make_workspace

pytestmark = pytest.mark.filterwarnings("ignore:Using `httpx`")
SMALL = 14  # base examples in the small workspace: trains in seconds


def small_workspace(root):
    ws = make_workspace(root)
    keep = sorted(ws.base.glob("*.json"))[:SMALL]
    for p in sorted(ws.base.glob("*.json")):
        if p not in keep:
            p.unlink()
    return ws


def digest(d):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(d.iterdir()) if p.is_file()}


def consistent(model_dir) -> set:
    """The corpus versions the model files of a folder were trained on (one when the folder is whole)."""
    return {json.loads((model_dir / f"{n}.json").read_text())["corpus_version"] for n in ("perception", "annotation", "behavior")}


def approve_one(ws, grounder):
    from toolkit.annotate import ops
    from toolkit.annotate.propose import propose
    from toolkit.annotate.queue import add_items
    from toolkit.annotate.users import User

    it = add_items(ws, [("get the ball", None, "t")], default_context={"world": "kitchen"}, double_share=0.0)[0]
    p = propose(grounder, it["text"], it["context"])
    ops.save_example(ws, User("ana", "annotator"), it["id"], {k: p[k] for k in ("text", "tree", "context", "groundings")}, 0)
    ops.review(ws, User("rev", "reviewer"), it["id"], "approve", 1)
    return it["id"]


@pytest.mark.slow
def test_retrain_from_the_app(tmp_path, grounder):
    from starlette.testclient import TestClient

    from toolkit.annotate.server import create_app
    from toolkit.annotate.users import add_user

    ws = small_workspace(tmp_path)
    eid = approve_one(ws, grounder)
    models = tmp_path / "models"
    shutil.copytree(MODELS, models)
    rev, ana = add_user(ws, "rev", "reviewer"), add_user(ws, "ana")
    app = create_app(ws, models)
    with TestClient(app) as c:
        old = c.get("/api/config", headers=auth(ana)).json()["models"]
        assert c.post("/api/retrain", json={}, headers=auth(ana)).status_code == 400  # reviewers only
        r = c.post("/api/retrain", json={"folds": 2}, headers=auth(rev))
        assert r.status_code == 200 and r.json()["state"] == "running"
        assert c.post("/api/retrain", json={"folds": 2}, headers=auth(rev)).status_code == 400  # one at a time
        t0 = time.time()
        while c.get("/api/retrain", headers=auth(ana)).json()["state"] == "running" and time.time() - t0 < 240:
            time.sleep(0.5)
        st = c.get("/api/retrain", headers=auth(ana)).json()
        assert st["state"] == "done", st.get("error")
        assert st["examples"] == SMALL + 1
        assert set(st["before"]["models"]) == set(st["after"]["models"]) == {"perception", "annotation", "behavior"}
        new = c.get("/api/config", headers=auth(ana)).json()["models"]
        assert new != old and consistent(models) == {new}  # the app serves the models it just trained
        # a second retraining knows the figures of the models in use: no second "before" evaluation
        c.post("/api/retrain", json={"folds": 2, "evaluate": False}, headers=auth(rev))
        t0 = time.time()
        while c.get("/api/retrain", headers=auth(ana)).json()["state"] == "running" and time.time() - t0 < 240:
            time.sleep(0.5)
        st2 = c.get("/api/retrain", headers=auth(ana)).json()
        assert st2["state"] == "done" and st2["stages"] == ["train"] and st2["before"] == st["after"]
    train_set = {p.stem for p in (ws.meta / "train-set").glob("*.json")}
    assert eid in train_set and len(train_set) == SMALL + 1


def test_stopped_early_keeps_the_models(tmp_path, grounder):
    from toolkit.annotate.propose import Models
    from toolkit.annotate.retrain import Retrainer
    from toolkit.annotate.store import Index

    ws = small_workspace(tmp_path)
    models = tmp_path / "models"
    shutil.copytree(MODELS, models)
    before = digest(models)
    m = Models(models)
    g = m.get()
    rt = Retrainer(ws, Index(ws), models, on_models=m.reload)
    assert rt.start(evaluate=False)["state"] == "running"
    deadline = time.monotonic() + 60
    while rt._proc is None:  # stop as soon as the training's process is up, however fast the machine
        assert rt.running and time.monotonic() < deadline, rt.status()
        time.sleep(0.02)
    assert rt.stop()
    st = rt.wait(60)
    assert st["state"] == "failed" and "stopped" in st["error"]
    assert m.get() is g and digest(models) == before


def test_failed_training_keeps_the_models(tmp_path, grounder):
    from toolkit.annotate.propose import Models
    from toolkit.annotate.retrain import Retrainer
    from toolkit.annotate.store import Index

    ws = small_workspace(tmp_path)
    approve_one(ws, grounder)
    models = tmp_path / "models"
    shutil.copytree(MODELS, models)
    before = digest(models)
    m = Models(models)
    g = m.get()
    st = Retrainer(ws, Index(ws), tmp_path / "blocked" / "x", on_models=m.reload)
    (tmp_path / "blocked").write_text("a file where the model folder's parent should be")
    out = st.run(evaluate=False)  # `aptk nlu train` cannot write its folder: exit status 2
    assert out["state"] == "failed" and "nlu train" in out["error"]
    assert m.get() is g and digest(models) == before


@pytest.mark.slow
def test_stopped_training_leaves_the_folder_whole(tmp_path):
    """Stop `aptk nlu train` part way through: the folder holds the old models or the new ones, never a mix."""
    from toolkit.annotate.retrain import Retrainer
    from toolkit.annotate.store import Index, Workspace

    corpus = tmp_path / "corpus"
    corpus.mkdir()
    shutil.copytree(REPO / "corpus" / "base", corpus / "base")  # the whole bundled corpus: a long training
    ws = Workspace.open(corpus)
    models = tmp_path / "models"
    shutil.copytree(MODELS, models)
    old = consistent(models)
    rt = Retrainer(ws, Index(ws), models)
    rt.start(evaluate=False)
    # stop once the first model is in the training's temporary folder (beside the model folder), so the
    # stop lands part way through however fast the machine is
    deadline = time.monotonic() + 300
    while not any(any(p.glob("*.json")) for p in tmp_path.glob(".models.tmp-*")):
        assert rt.running and time.monotonic() < deadline, rt.status()
        time.sleep(0.05)
    assert rt.stop()
    st = rt.wait(60)
    assert st["state"] == "failed" and "stopped" in st["error"]
    assert consistent(models) == old and len(consistent(models)) == 1
    from toolkit.nlu.grounder import Grounder

    Grounder.load(models)  # and it loads
