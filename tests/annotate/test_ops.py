"""The operations under the CLI and the HTTP layer: double annotation and agreement, export/import,
queue sources, the CLI commands."""

from __future__ import annotations

import copy
import json

import pytest


def _user(name, role="annotator"):
    from toolkit.annotate.users import User

    return User(name, role)


def _proposal_doc(grounder, item):
    from toolkit.annotate.propose import propose

    p = propose(grounder, item["text"], item["context"])
    return copy.deepcopy({"id": item["id"], "text": p["text"], "tree": p["tree"], "context": p["context"], "groundings": p["groundings"]})


def test_double_annotation_agreement_and_adjudication(ws, grounder):
    from toolkit.annotate import ops
    from toolkit.annotate.agreement import agreement, kappa
    from toolkit.annotate.propose import score
    from toolkit.annotate.queue import add_items, open_items

    texts = ["get the ball", "go to the crackers box", "fetch the apple in the bucket", "retrieve the ball inside the box"]
    items = add_items(ws, [(t, None, "t") for t in texts], default_context={"world": "kitchen"}, double_share=1.0,
                      scorer=lambda t, c: score(grounder, t, c))
    assert all(i["double"] for i in items)
    ana, bob, rev = _user("ana"), _user("bob"), _user("rev", "reviewer")
    for it in items:
        ops.save_example(ws, ana, it["id"], _proposal_doc(grounder, it), 0)
        assert it["id"] in [i["id"] for i in open_items(ws, "bob")]  # still needs a second annotator
        ops.save_example(ws, bob, it["id"], _proposal_doc(grounder, it), 0)
        # the example itself stays ana's: bob's version went to his own file
        stored = json.loads(ws.example_path(it["id"]).read_text())
        assert stored["origin"]["annotator"] == "ana" and stored["origin"]["version"] == 1
        assert ws.double_path(it["id"], "bob").is_file() and ws.double_path(it["id"], "ana").is_file()
    assert open_items(ws, "carl") == []  # both annotations in: done
    rep = agreement(ws)
    assert rep["pairs"] == 4
    for layer in ("perception", "annotation", "behavior"):
        assert rep["layers"][layer]["exact_match"] == 1.0 and rep["layers"][layer]["kappa"] == 1.0
    # make one real disagreement by hand (a different target object) and see it in the figures
    p = ws.double_path(items[0]["id"], "bob")
    d = json.loads(p.read_text())
    d["groundings"]["0"]["behavior"] = ["retrieve(ball_1)"]
    p.write_text(json.dumps(d))
    rep = agreement(ws)
    assert rep["layers"]["behavior"]["exact_match"] == 0.75 and rep["layers"]["behavior"]["kappa"] < 1.0
    assert rep["layers"]["perception"]["exact_match"] == 1.0
    assert [i["same"] for i in rep["items"]].count(False) == 1
    v = ops.versions(ws, items[0]["id"])
    assert set(v["annotators"]) == {"ana", "bob"}
    # the reviewer adjudicates: edits the example itself (not a third version) and approves
    doc = _proposal_doc(grounder, items[0])
    saved = ops.save_example(ws, rev, items[0]["id"], doc, 1, target="example")
    assert saved["origin"]["version"] == 2 and not ws.double_path(items[0]["id"], "rev").exists()
    ops.review(ws, rev, items[0]["id"], "approve", 2)
    # kappa itself: chance-corrected
    assert kappa([(True, True), (False, False)]) == 1.0
    assert kappa([(True, False), (False, True)]) < 0
    assert kappa([]) is None


def test_export_import_roundtrip_jsonl_and_h2sl(ws, grounder, tmp_path):
    from toolkit.annotate import ops
    from toolkit.annotate.exchange import export_h2sl, export_jsonl, from_h2sl, import_h2sl, import_jsonl
    from toolkit.annotate.queue import add_items
    from toolkit.annotate.store import AnnotateError, Index

    items = add_items(ws, [(t, None, "t") for t in ("get the ball", "retrieve the ball inside the box", "pick up the can on the table")],
                      default_context={"world": "kitchen"}, double_share=0.0)
    ana, rev = _user("ana"), _user("rev", "reviewer")
    for it in items:
        ops.save_example(ws, ana, it["id"], _proposal_doc(grounder, it), 0)
    for it in items[:2]:
        ops.review(ws, rev, it["id"], "approve", 1)
    idx = Index(ws)
    data = export_jsonl(idx)
    lines = [json.loads(x) for x in data.decode().splitlines()]
    assert [d["id"] for d in lines] == [i["id"] for i in items[:2]]  # approved only
    assert len(export_jsonl(idx, include_base=True).splitlines()) == 2 + len(list(ws.base.glob("*.json")))
    # JSONL back into a fresh workspace: identical files
    from annotate_helpers import make_workspace

    ws2 = make_workspace(tmp_path / "other")
    f = tmp_path / "approved.jsonl"
    f.write_bytes(data)
    assert import_jsonl(ws2, f) == 2
    for d in lines:
        assert json.loads(ws2.example_path(d["id"]).read_text()) == d
    with pytest.raises(AnnotateError, match="--force"):
        import_jsonl(ws2, f)
    # h2sl XML: the three layers in h2sl's kinds, read back to the same groundings and world
    out = tmp_path / "h2sl"
    assert export_h2sl(idx, out) == 2
    assert (out / f"{items[0]['id']}.xml").read_text().startswith("<?xml")
    back = {d["id"]: d for d in from_h2sl(out)}
    for d in lines:
        b = back[d["id"]]
        assert b["tree"] == d["tree"] and b["groundings"] == d["groundings"] and b["context"] == {"world": "kitchen"}
    ws3 = make_workspace(tmp_path / "third")
    assert import_h2sl(ws3, out) == 2
    # the generic h2sl reader of the language area reads the files too
    from toolkit.nlu.h2sl import import_dir

    assert len(import_dir(out)) == 2


def test_queue_sources_and_refusals(ws, tmp_path):
    from toolkit.annotate.queue import add_items, is_double, read_sources
    from toolkit.annotate.store import AnnotateError

    f = tmp_path / "new.txt"
    f.write_text("# instructions people typed\ngo to the chair\n\nget the apple   # a comment\n", encoding="utf-8")
    src = read_sources([f])
    assert [(t, s) for t, _c, s in src] == [("go to the chair", "new.txt:2"), ("get the apple", "new.txt:4")]
    with pytest.raises(AnnotateError, match="no such file"):
        read_sources([tmp_path / "missing.txt"])
    new = add_items(ws, src, default_context={"world": "office"}, double_share=0.1)
    assert [i["id"] for i in new] == ["a000001", "a000002"] and new[0]["context"] == {"world": "office"}
    share = sum(is_double(f"a{i:06d}", 0.1) for i in range(1, 2001)) / 2000
    assert 0.07 < share < 0.13
    with pytest.raises(AnnotateError, match="between 0 and 1"):
        add_items(ws, src, double_share=1.5)


def test_cli_user_queue_agreement_export(ws, tmp_path, capsys):
    from toolkit.cli import main

    corpus = str(ws.root)
    assert main(["annotate", "user", "add", "ana", "--corpus", corpus]) == 0
    token = capsys.readouterr().out.strip().splitlines()[-1]
    assert len(token) >= 30 and token not in (ws.meta / "users.json").read_text()
    assert main(["annotate", "user", "add", "ana", "--corpus", corpus]) == 2  # exists: needs --force
    assert "--force" in capsys.readouterr().err
    f = tmp_path / "q.txt"
    f.write_text("go to the chair\nget the apple\n")
    from annotate_helpers import MODELS, REPO

    assert main(["annotate", "queue", "add", str(f), "--corpus", corpus, "--models", str(MODELS), "--world", "kitchen"]) == 0
    assert "queued 2 instructions" in capsys.readouterr().out
    assert main(["annotate", "queue", "add", str(f), "--corpus", corpus, "--world", "atlantis"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("aptk: error:") and "atlantis" in err and "Traceback" not in err
    wf = REPO / "toolkit" / "sim" / "worlds" / "outdoor-exploratory.yaml"
    assert main(["annotate", "queue", "add", str(f), "--corpus", corpus, "--models", str(MODELS), "--world-file", str(wf)]) == 0
    capsys.readouterr()
    assert main(["annotate", "queue", "list", "--corpus", corpus, "--json"]) == 0
    items = json.loads(capsys.readouterr().out)
    assert len(items) == 4 and sum("objects" in i["context"] for i in items) == 2  # a world file's objects, inline
    assert main(["corpus", "agreement", "--corpus", corpus, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["pairs"] == 0
    out = tmp_path / "x.jsonl"
    assert main(["annotate", "export", "--out", str(out), "--corpus", corpus]) == 0
    assert main(["annotate", "export", "--out", str(out), "--corpus", corpus]) == 2  # never overwrites without --force
    capsys.readouterr()
    assert main(["annotate", "serve", "--corpus", str(tmp_path / "nowhere")]) == 2
    assert "no corpus folder" in capsys.readouterr().err



@pytest.mark.slow
def test_queue_from_an_ingested_dataset(ws, grounder, tmp_path):
    """The committed sample log, ingested: its /instruction becomes an item, its /sim/world the context."""
    import subprocess
    import sys

    from annotate_helpers import REPO
    from toolkit.annotate.propose import propose
    from toolkit.annotate.queue import add_items, read_sources

    ds = tmp_path / "ds"
    subprocess.run([sys.executable, "-m", "toolkit.cli", "ingest", str(REPO / "logs" / "sample-indoor.bag"), "--out", str(ds)],
                   check=True, cwd=str(REPO), stdout=subprocess.DEVNULL)
    src = read_sources([ds])
    assert [t for t, _c, _s in src] == ["retrieve the ball inside the box"]
    ctx = src[0][1]
    assert "objects" in ctx and {"ball", "box"} <= {o["type"] for o in ctx["objects"]}  # not a corpus world: inline
    it = add_items(ws, src, double_share=0.0)[0]
    p = propose(grounder, it["text"], it["context"])
    assert p["behavior"] is not None and p["groundings"]["0"]["perception"] == ["ball", "box"]
    assert {o["id"] for o in p["map"]["objects"]} == {o["id"] for o in ctx["objects"]}


def test_corpus_build_leaves_annotated_examples_alone(ws, grounder):
    """`aptk corpus build` writes corpus/base only: an annotated example is never overwritten by it."""
    from toolkit.annotate import ops
    from toolkit.annotate.queue import add_items
    from toolkit.cli import main

    it = add_items(ws, [("get the ball", None, "t")], default_context={"world": "kitchen"}, double_share=0.0)[0]
    ops.save_example(ws, _user("ana"), it["id"], _proposal_doc(grounder, it), 0)
    before = ws.example_path(it["id"]).read_bytes()
    assert main(["corpus", "build", "--out", str(ws.base)]) == 0
    assert ws.example_path(it["id"]).read_bytes() == before
    assert sorted(p.name for p in ws.annotated.iterdir()) == [f"{it['id']}.json"]
