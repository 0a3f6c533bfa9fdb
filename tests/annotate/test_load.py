"""Eight clients on loopback saving and reading for a bounded time: every accepted write is on disk,
every refused one was told so (409), and the corpus validates afterwards."""

from __future__ import annotations

import copy
import json
import threading
import time

import numpy as np
import pytest

from annotate_helpers import LiveServer, auth, free_port

CLIENTS = 8
SECONDS = 6.0


@pytest.fixture()
def crowd(ws):
    from toolkit.annotate.users import add_user

    return [(f"user{i}", add_user(ws, f"user{i}")) for i in range(CLIENTS)]


def test_eight_clients_save_and_read(ws, crowd, grounder):
    import httpx

    from toolkit.annotate.propose import propose
    from toolkit.annotate.queue import add_items
    from toolkit.nlu.validate import validate_corpus

    texts = ["get the ball", "go to the crackers box", "retrieve the ball inside the box", "fetch the apple in the bucket"]
    items = add_items(ws, [(t, None, "load") for t in texts], default_context={"world": "kitchen"}, double_share=0.0)
    docs = {}
    for it in items:
        p = propose(grounder, it["text"], it["context"])
        docs[it["id"]] = {k: p[k] for k in ("text", "tree", "context", "groundings")}
    accepted: list[tuple[str, int, str]] = []
    refused: list[tuple[str, int]] = []
    other: list[tuple[int, str]] = []
    reads = [0]
    lock = threading.Lock()
    with LiveServer(ws, free_port()) as srv:
        deadline = time.time() + SECONDS

        def client(k: int, name: str, token: str) -> None:
            rng = np.random.default_rng(k)
            known = {eid: 0 for eid in docs}
            with httpx.Client(base_url=srv.url, headers=auth(token), timeout=30) as c:
                while time.time() < deadline:
                    eid = list(docs)[int(rng.integers(len(docs)))]
                    if rng.random() < 0.5:
                        r = c.get(f"/api/examples?text={eid}") if rng.random() < 0.5 else c.get("/api/queue")
                        assert r.status_code == 200
                        with lock:
                            reads[0] += 1
                        continue
                    v = known[eid]
                    r = c.put(f"/api/examples/{eid}", json={"example": copy.deepcopy(docs[eid]), "version": v})
                    with lock:
                        if r.status_code == 200:
                            accepted.append((eid, r.json()["version"], name))
                            known[eid] = r.json()["version"]
                        elif r.status_code == 409:
                            refused.append((eid, v))
                            cur = r.json()["current"]
                            known[eid] = cur["origin"]["version"] if cur else 0
                        else:
                            other.append((r.status_code, r.text))

        threads = [threading.Thread(target=client, args=(k, n, t)) for k, (n, t) in enumerate(crowd)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(SECONDS + 60)
    print(f"8 clients, {SECONDS:.0f} s: {len(accepted)} saves accepted, {len(refused)} refused with 409, {reads[0]} reads")
    assert other == []
    assert len(accepted) >= 20 and len(refused) >= 1 and reads[0] >= 20, (len(accepted), len(refused), reads[0])
    for eid in docs:
        mine = sorted(v for e, v, _n in accepted if e == eid)
        on_disk = json.loads(ws.example_path(eid).read_text())
        final = on_disk["origin"]["version"]
        assert mine == list(range(1, final + 1))  # each version accepted once: nothing overwritten silently
        by_version = {h["version"]: h["by"] for h in on_disk["origin"]["history"]}
        for e, v, n in accepted:
            if e == eid:
                assert by_version[v] == n  # and every accepted write is recorded in the file
    rep = validate_corpus(ws.annotated)
    assert rep["errors"] == [] and rep["files"] == len(docs)
    assert not list(ws.annotated.glob(".*tmp*"))  # no temporaries left behind
