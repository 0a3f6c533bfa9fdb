"""The HTTP layer with Starlette's test client: the annotate path, versions and conflicts, review,
and the refusals (no token, cross-site, bad JSON, oversized bodies, traversal, unknown symbols)."""

from __future__ import annotations

import copy
import json

import pytest
from annotate_helpers import auth

pytestmark = pytest.mark.filterwarnings("ignore:Using `httpx`")


def files(ws) -> dict:
    out = {}
    for p in sorted(ws.root.rglob("*")):
        if p.is_file() and p.name != ".lock":
            out[str(p.relative_to(ws.root))] = p.read_bytes()
    return out


def item(queued, text):
    return next(i for i in queued if i["text"] == text)


def example_from(proposal, eid):
    return copy.deepcopy({"id": eid, "text": proposal["text"], "tree": proposal["tree"], "context": proposal["context"], "groundings": proposal["groundings"]})


def open_item(client, token, eid):
    r = client.get(f"/api/examples/{eid}", headers=auth(token))
    assert r.status_code == 200, r.text
    return r.json()


def test_page_and_assets_ship_in_the_package(client):
    r = client.get("/")
    assert r.status_code == 200 and "text/html" in r.headers["content-type"]
    assert "script-src 'self'" in r.headers["content-security-policy"] and "unsafe-inline" not in r.headers["content-security-policy"]
    assert r.headers["x-content-type-options"] == "nosniff"
    for name in ("app.js", "app.css"):
        assert client.get(f"/static/{name}").status_code == 200
    assert ".innerHTML" not in client.get("/static/app.js").text  # texts are set with textContent only


def test_queue_is_ordered_by_uncertainty(client, tokens, queued):
    items = client.get("/api/queue", headers=auth(tokens["ana"])).json()["items"]
    assert len(items) == len(queued)
    keys = [(i["uncertainty"], i["id"]) for i in items]
    assert keys == sorted(keys)


def test_annotate_save_review(client, ws, tokens, queued):
    it = item(queued, "get the ball")
    d = open_item(client, tokens["ana"], it["id"])
    assert d["version"] == 0 and d["doc"] is None
    p = d["proposal"]
    assert p["tree"].startswith("(S (VP (VB get)") and {"perception", "annotation", "behavior"} <= set(p["groundings"]["0"])
    assert {o["id"] for o in p["map"]["objects"]} >= {"ball_1", "ball_2", "box_2"}
    ex = example_from(p, it["id"])
    ex["groundings"]["0"]["behavior"] = ["retrieve(ball_2)"]
    ex["groundings"]["0.0"]["behavior"] = ["retrieve(ball_2)"]
    r = client.put(f"/api/examples/{it['id']}", json={"example": ex, "version": 0}, headers=auth(tokens["ana"]))
    assert r.status_code == 200, r.text
    on_disk = json.loads(ws.example_path(it["id"]).read_text())
    assert on_disk["schema"] == "aptk-corpus/1" and on_disk["origin"]["annotator"] == "ana"
    assert on_disk["origin"]["version"] == 1 and on_disk["origin"]["status"] == "submitted" and on_disk["origin"]["annotated_at"]
    # the item left ana's queue; a plain annotator cannot approve; a reviewer can
    assert it["id"] not in [i["id"] for i in client.get("/api/queue", headers=auth(tokens["ana"])).json()["items"]]
    r = client.post(f"/api/examples/{it['id']}/review", json={"action": "approve", "version": 1}, headers=auth(tokens["ana"]))
    assert r.status_code == 403
    r = client.post(f"/api/examples/{it['id']}/review", json={"action": "reject", "version": 1, "comment": ""}, headers=auth(tokens["rev"]))
    assert r.status_code == 400  # a rejection needs a comment
    r = client.post(f"/api/examples/{it['id']}/review", json={"action": "approve", "version": 1}, headers=auth(tokens["rev"]))
    assert r.status_code == 200
    assert json.loads(ws.example_path(it["id"]).read_text())["origin"]["status"] == "approved"
    found = client.get("/api/examples?status=approved&class=ball", headers=auth(tokens["ana"])).json()
    assert [e["id"] for e in found["examples"]] == [it["id"]]
    from toolkit.nlu.validate import validate_corpus

    assert validate_corpus(ws.annotated)["errors"] == []


def test_stale_save_is_refused_with_both_versions(client, ws, tokens, queued):
    it = item(queued, "go to the crackers box")
    p = open_item(client, tokens["ana"], it["id"])["proposal"]
    ex = example_from(p, it["id"])
    assert client.put(f"/api/examples/{it['id']}", json={"example": ex, "version": 0}, headers=auth(tokens["ana"])).status_code == 200
    before = ws.example_path(it["id"]).read_bytes()
    r = client.put(f"/api/examples/{it['id']}", json={"example": ex, "version": 0}, headers=auth(tokens["bob"]))
    assert r.status_code == 409
    assert r.json()["current"]["origin"]["annotator"] == "ana" and r.json()["current"]["origin"]["version"] == 1
    assert ws.example_path(it["id"]).read_bytes() == before
    # an explicit save over version 1 is accepted and recorded
    r = client.put(f"/api/examples/{it['id']}", json={"example": ex, "version": 1}, headers=auth(tokens["bob"]))
    assert r.status_code == 200 and r.json()["version"] == 2
    o = json.loads(ws.example_path(it["id"]).read_text())["origin"]
    assert o["annotator"] == "ana" and o["edited_by"] == "bob" and [h["by"] for h in o["history"]] == ["ana", "bob"]


def test_invalid_example_is_refused_and_nothing_changes(client, ws, tokens, queued):
    it = item(queued, "get the ball")
    p = open_item(client, tokens["ana"], it["id"])["proposal"]
    snapshot = files(ws)
    cases = []
    wrong_target = example_from(p, it["id"])  # the far ball: not the nearest one the words describe
    for path in ("0", "0.0"):
        wrong_target["groundings"][path]["behavior"] = ["retrieve(ball_1)"]
    cases.append(wrong_target)
    unknown_class = example_from(p, it["id"])
    unknown_class["groundings"]["0.0.1"]["perception"] = ["unicorn"]
    cases.append(unknown_class)
    unknown_rel = example_from(p, it["id"])
    unknown_rel["groundings"]["0"]["annotation"] = ["exists(ball)", "under(ball,box)"]
    cases.append(unknown_rel)
    for ex in cases:
        v = client.post("/api/validate", json={"example": ex}, headers=auth(tokens["ana"])).json()
        assert not v["ok"] and v["errors"]
        r = client.put(f"/api/examples/{it['id']}", json={"example": ex, "version": 0}, headers=auth(tokens["ana"]))
        assert r.status_code == 422 and r.json()["errors"]
    errs = client.post("/api/validate", json={"example": wrong_target}, headers=auth(tokens["ana"])).json()["errors"]
    assert errs[0]["path"] == "0" and "nearest" in errs[0]["message"]
    errs = client.post("/api/validate", json={"example": unknown_class}, headers=auth(tokens["ana"])).json()["errors"]
    assert any(e["path"] == "0.0.1" and "unicorn" in e["message"] for e in errs)
    assert files(ws) == snapshot


def test_markup_is_kept_as_text(client, ws, tokens):
    text = "go to the <script>alert(1)</script> box"
    r = client.post("/api/queue", json={"text": text, "context": {"world": "kitchen"}}, headers=auth(tokens["ana"]))
    assert r.status_code == 200
    eid = r.json()["items"][0]["id"]
    d = open_item(client, tokens["ana"], eid)
    assert "<script>" in d["item"]["text"]  # stored and answered as data; the page sets it with textContent
    assert r.headers["content-type"].startswith("application/json")


def test_refusals(client, ws, tokens, queued):
    snapshot = files(ws)
    t = auth(tokens["ana"])
    eid = queued[0]["id"]
    assert client.get("/api/queue").status_code == 401
    assert client.get("/api/queue", headers=auth("not-a-token")).status_code == 401
    assert client.get("/api/health").status_code == 200
    assert client.get("/api/queue?limit=lots", headers=t).status_code == 400
    good = {"example": {"id": eid}, "version": 0}
    # cross-site writes
    r = client.put(f"/api/examples/{eid}", json=good, headers={**t, "Origin": "http://evil.example"})
    assert r.status_code == 403
    r = client.put(f"/api/examples/{eid}", json=good, headers={**t, "Sec-Fetch-Site": "cross-site"})
    assert r.status_code == 403
    r = client.put(f"/api/examples/{eid}", content=b"text=1", headers={**t, "Content-Type": "application/x-www-form-urlencoded"})
    assert r.status_code == 415
    # malformed and oversized bodies
    r = client.put(f"/api/examples/{eid}", content=b"{not json", headers={**t, "Content-Type": "application/json"})
    assert r.status_code == 400 and "JSON" in r.json()["error"]
    r = client.put(f"/api/examples/{eid}", content=b"[1, 2]", headers={**t, "Content-Type": "application/json"})
    assert r.status_code == 400
    big = json.dumps({"example": {"text": "x" * 400_000}, "version": 0}).encode()
    r = client.put(f"/api/examples/{eid}", content=big, headers={**t, "Content-Type": "application/json"})
    assert r.status_code == 413
    # ids that try to leave the corpus folder
    for bad in ("..%2F..%2Fetc%2Fpasswd", "..", "a.b", "%2e%2e"):
        r = client.put(f"/api/examples/{bad}", json=good, headers=t)
        assert r.status_code in (400, 404), (bad, r.status_code)
        assert client.get(f"/api/examples/{bad}", headers=t).status_code in (400, 404)
    sneaky = {"id": "../../x", "text": "a", "tree": "(S (VB a))", "context": {}, "groundings": {}}
    r = client.put("/api/examples/x", json={"example": sneaky, "version": 0}, headers=t)
    assert r.status_code == 400
    assert client.get("/static/..%2Fstore.py").status_code == 404
    assert client.get("/static/store.py").status_code == 404
    # a base example is not edited here, a version must be an integer, a context world must exist
    base = {"id": "b001", "text": "t", "tree": "(S (VB t))", "context": {}, "groundings": {}}
    r = client.put("/api/examples/b001", json={"example": base, "version": 1}, headers=t)
    assert r.status_code in (403, 422)
    r = client.put(f"/api/examples/{eid}", json={"example": {"id": eid}, "version": "1"}, headers=t)
    assert r.status_code == 400
    r = client.post("/api/queue", json={"text": "go to the box", "context": {"world": "../../etc"}}, headers=t)
    assert r.status_code == 400
    r = client.post("/api/queue", json={"text": "x" * 400}, headers=t)
    assert r.status_code == 400
    assert files(ws) == snapshot


def test_host_header_must_be_loopback(ws, tokens):
    from starlette.testclient import TestClient

    from annotate_helpers import MODELS
    from toolkit.annotate.server import allowed_hosts_for, create_app

    app = create_app(ws, MODELS, allowed_hosts=allowed_hosts_for("127.0.0.1", 8765))
    with TestClient(app, base_url="http://127.0.0.1:8765") as c:
        assert c.get("/api/health").status_code == 200
        assert c.get("/api/health", headers={"Host": "attacker.example:8765"}).status_code == 421


def test_binding_elsewhere_needs_tokens(ws):
    from toolkit.annotate.server import serve
    from toolkit.annotate.store import AnnotateError

    with pytest.raises(AnnotateError, match="refusing to bind 0.0.0.0"):
        serve(ws, host="0.0.0.0", port=1)


def test_tokens_are_stored_hashed(ws, tokens):
    raw = (ws.meta / "users.json").read_text()
    for tok in tokens.values():
        assert tok not in raw
    assert raw.count("token_sha256") == 3


def test_search_stats_export(client, ws, tokens):
    t = auth(tokens["ana"])
    st = client.get("/api/stats", headers=t).json()
    assert st["examples"] == len(list(ws.base.glob("*.json")))
    assert st["coverage"]["classes"] == "20/20"
    r = client.get("/api/examples?text=crackers&behavior=pickup", headers=t).json()
    assert r["total"] >= 1 and all("crackers" in e["text"] and e["behavior"].startswith("pickup(") for e in r["examples"])
    r = client.get("/api/examples?relation=inside&status=base", headers=t).json()
    assert r["total"] >= 1 and all("inside" in e["relations"] for e in r["examples"])
    assert client.get("/api/export.jsonl", headers=t).content == b""  # nothing approved yet


def test_an_example_without_a_world_trains_perception_and_annotation(client, ws, tokens, queued):
    """Words no corpus world fits ("pick the mug up from the box"): saved without a context, no behavior layer."""
    r = client.post("/api/queue", json={"text": "pick the mug up from the box"}, headers=auth(tokens["ana"]))
    eid = r.json()["items"][0]["id"]
    p = client.post("/api/propose", json={"text": "pick the mug up from the box", "context": {}}, headers=auth(tokens["ana"])).json()
    assert "map" not in p and all("behavior" not in g for g in p["groundings"].values())
    assert p["groundings"]["0"]["perception"] == ["box", "mug"]
    r = client.put(f"/api/examples/{eid}", json={"example": example_from(p, eid), "version": 0}, headers=auth(tokens["ana"]))
    assert r.status_code == 200, r.text
    from toolkit.nlu.validate import validate_corpus

    assert validate_corpus(ws.annotated)["errors"] == []
