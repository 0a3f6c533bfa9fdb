"""Server times of the annotation tool with a corpus of 2,000 examples (the bundled base plus augmented
variants saved as annotated examples), measured through the app in process (Starlette's test client:
routing, guard, JSON and the operation, no network): the page, the corpus list and statistics, the
queue, a proposal (parse + three models + map), a save (validate + versioned atomic write), and the
retraining of the bundled corpus (`aptk nlu train` as the app runs it). Each beside its target from
issue 16. Writes bench/results/annotate_server.json.

Run: nice -n 10 .venv/bin/python -m bench.annotate_server [--examples 2000] [--reps 30] [--no-retrain]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

from toolkit.atomic import write_json_atomic

REPO = Path(__file__).resolve().parents[1]
TARGETS_MS = {"page": 200.0, "list": 200.0, "stats": 200.0, "queue": 200.0, "proposal": 150.0, "save": 50.0}
RETRAIN_TARGET_S = 60.0
TEXTS = ["get the ball", "retrieve the ball inside the box", "go to the crackers box", "pick up the can on the table",
         "fetch the apple in the bucket", "bring me the mug on the table", "could you please retrieve the ball that is inside the box",
         "go and get the apple inside the box", "pick the mug up from the box", "drive to the chair next to the table"]


def build_workspace(root: Path, n: int):
    from toolkit.annotate.store import Workspace
    from toolkit.nlu.augment import augment
    from toolkit.nlu.corpus import load_corpus

    corpus = root / "corpus"
    corpus.mkdir()
    shutil.copytree(REPO / "corpus" / "base", corpus / "base")
    ws = Workspace.open(corpus)
    base = load_corpus(corpus / "base")
    need = max(0, n - len(base))
    per = max(1, -(-need // len(base)))
    variants = [e for e in augment(base, per_entry=per, seed=0) if e.origin.get("kind") == "augmented"][:need]
    for k, e in enumerate(variants):
        d = e.to_json()
        d["id"] = e.id.replace(".", "_")
        d["origin"] = {"kind": "annotated", "annotator": f"user{k % 5}", "version": 1, "status": ("approved", "submitted")[k % 2],
                       "from": e.base_id, "history": []}
        (ws.annotated / f"{d['id']}.json").write_text(json.dumps(d), encoding="utf-8")
    return ws, len(base) + len(variants)


def timed(fn, reps: int) -> list[float]:
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def stat(ms: list[float]) -> dict:
    s = sorted(ms)
    return {"median_ms": round(statistics.median(s), 2), "p95_ms": round(s[min(len(s) - 1, int(0.95 * len(s)))], 2), "n": len(s)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--examples", type=int, default=2000)
    ap.add_argument("--reps", type=int, default=30)
    ap.add_argument("--no-retrain", action="store_true")
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore", message="Using `httpx`")
    from starlette.testclient import TestClient

    from toolkit.annotate.propose import score
    from toolkit.annotate.queue import add_items
    from toolkit.annotate.server import create_app
    from toolkit.annotate.users import add_user

    tmp = Path(tempfile.mkdtemp(prefix="aptk-annotate-bench-"))
    try:
        t0 = time.perf_counter()
        ws, n = build_workspace(tmp, args.examples)
        build_s = time.perf_counter() - t0
        token = add_user(ws, "bench")
        h = {"Authorization": f"Bearer {token}"}
        app = create_app(ws)
        st = app.app.state.annotate
        g = st.models.get()
        items = add_items(ws, [(TEXTS[i % len(TEXTS)], None, "bench") for i in range(args.reps + 5)], default_context={"world": "kitchen"},
                          double_share=0.0, scorer=lambda t, c: score(g, t, c))
        res: dict = {}
        with TestClient(app) as c:
            t0 = time.perf_counter()
            assert c.get("/api/examples?limit=5000", headers=h).json()["total"] == n
            res["first_list_ms"] = round((time.perf_counter() - t0) * 1e3, 1)  # reads and indexes every file once
            res["page"] = stat(timed(lambda: c.get("/"), args.reps))
            res["list"] = stat(timed(lambda: c.get("/api/examples?limit=5000", headers=h), args.reps))
            res["search"] = stat(timed(lambda: c.get("/api/examples?text=ball&relation=inside&status=approved", headers=h), args.reps))
            res["stats"] = stat(timed(lambda: c.get("/api/stats", headers=h), args.reps))
            res["queue"] = stat(timed(lambda: c.get("/api/queue", headers=h), args.reps))
            k = iter(range(10**6))
            def one_proposal():
                c.post("/api/propose", json={"text": TEXTS[next(k) % len(TEXTS)], "context": {"world": "kitchen"}}, headers=h)

            res["proposal"] = stat(timed(one_proposal, args.reps))
            docs = []
            for it in items[: args.reps]:
                p = c.get(f"/api/examples/{it['id']}", headers=h).json()["proposal"]
                docs.append((it["id"], {f: p[f] for f in ("text", "tree", "context", "groundings")}))
            saves = iter(docs)
            codes = []

            def save():
                eid, d = next(saves)
                codes.append(c.put(f"/api/examples/{eid}", json={"example": d, "version": 0}, headers=h).status_code)

            res["save"] = stat(timed(save, len(docs)))
            res["save_status_codes"] = sorted(set(codes))
        if not args.no_retrain:
            out = tmp / "models"
            t0 = time.perf_counter()
            rc = subprocess.call([sys.executable, "-m", "toolkit.cli", "nlu", "train", "--corpus", str(REPO / "corpus" / "base"), "--out", str(out), "--quiet"],
                                 stdout=subprocess.DEVNULL, cwd=str(REPO))
            res["retrain_bundled_s"] = round(time.perf_counter() - t0, 1) if rc == 0 else None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    result = {"examples": n, "build_seconds": round(build_s, 1), **res,
              "targets_ms": TARGETS_MS, "retrain_target_s": RETRAIN_TARGET_S,
              "target_over_measured": {k: round(TARGETS_MS[k] / res[k]["median_ms"], 1) for k in TARGETS_MS if k in res},
              "note": "in-process server times on a 2-core machine shared with other work"}
    out = Path(__file__).resolve().parent / "results" / "annotate_server.json"
    write_json_atomic(out, result)
    print(f"annotation server, corpus of {n} examples (median / p95 ms, target, target/measured):")
    for key in ("page", "list", "search", "stats", "queue", "proposal", "save"):
        r = res[key]
        tgt = TARGETS_MS.get(key, TARGETS_MS["list"])
        print(f"  {key:<9} {r['median_ms']:8.2f} / {r['p95_ms']:8.2f}   target {tgt:5.0f}   {tgt / r['median_ms']:6.1f}x")
    print(f"  first list (reads every file): {res['first_list_ms']:.0f} ms")
    if "retrain_bundled_s" in res:
        print(f"  retrain of the bundled corpus (aptk nlu train): {res['retrain_bundled_s']} s  target {RETRAIN_TARGET_S:.0f} s")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
