"""The work queue: instructions waiting for annotation, ordered by the models' uncertainty.

Items come from a text file (one instruction a line, ``#`` comments), from the ``/instruction``
messages of ingested datasets (their ``/sim/world`` becomes the context), or typed in on the page.
Each item gets the example id it will be saved under. A share of the items (``double_share``, chosen
from a hash of the id so it is reproducible) goes to two annotators for the agreement figures.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
from pathlib import Path
from typing import Callable, Iterable

from .propose import corpus_worlds
from .store import AnnotateError, NotFound, Workspace, check_id

DEFAULT_DOUBLE_SHARE = 0.10
MAX_TEXT = 300  # characters of one instruction
QUEUE = "queue.json"


def now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds")


def is_double(eid: str, share: float) -> bool:
    h = int.from_bytes(hashlib.sha256(eid.encode()).digest()[:4], "big")
    return h % 10_000 < round(share * 10_000)


def context_from_spec(spec) -> dict:
    """A context for a world spec: the corpus world of that name when there is one, else inline objects."""
    if spec.name in corpus_worlds():
        return {"world": spec.name}
    hyp = spec.to_hypothesis()
    # inline objects are what the corpus format holds for a world outside corpus/worlds (as h2sl imports);
    # the corpus reader places them by position only, so containment is not carried over
    return {"objects": [{"id": o.id, "type": o.class_name, "position": [round(v, 4) for v in o.position],
                         "size": [round(v, 4) for v in o.size]} for o in hyp.objects]}


def read_sources(paths: Iterable[str | Path]) -> list[tuple[str, dict | None, str]]:
    """(text, context or None, source) from text files and dataset folders."""
    out: list[tuple[str, dict | None, str]] = []
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            from ..dataset.reader import Dataset

            ds = Dataset.open(p)
            spec = ds.world()
            ctx = context_from_spec(spec) if spec is not None else None
            ins = ds.instructions()
            if not ins:
                raise AnnotateError(f"{p}: the dataset has no /instruction messages to annotate")
            out += [(text, ctx, f"{p.name}@{stamp}") for stamp, text in ins]
        elif p.is_file():
            try:
                lines = p.read_text(encoding="utf-8").splitlines()
            except UnicodeDecodeError:
                raise AnnotateError(f"{p}: not a UTF-8 text file (expected one instruction a line)") from None
            for n, line in enumerate(lines, 1):
                text = line.split("#", 1)[0].strip()
                if text:
                    out.append((text, None, f"{p.name}:{n}"))
        else:
            raise AnnotateError(f"{p}: no such file or dataset folder")
    return out


def _clean_text(text: str, where: str) -> str:
    if not isinstance(text, str) or not text.strip():
        raise AnnotateError(f"{where}: empty instruction")
    t = " ".join(text.split())
    if len(t) > MAX_TEXT:
        raise AnnotateError(f"{where}: instruction of {len(t)} characters; at most {MAX_TEXT}")
    return t


def add_items(ws: Workspace, items: list[tuple[str, dict | None, str]], *, default_context: dict | None = None,
              double_share: float = DEFAULT_DOUBLE_SHARE, scorer: Callable[[str, dict | None], float] | None = None) -> list[dict]:
    """Append instructions to the queue; returns the new items (with their example ids)."""
    if not 0.0 <= double_share <= 1.0:
        raise AnnotateError(f"double share {double_share} must be between 0 and 1")
    cleaned = [(_clean_text(t, src), ctx or default_context, src) for t, ctx, src in items]
    scores = [scorer(t, ctx) if scorer else 1.0 for t, ctx, _src in cleaned]  # scored outside the lock
    with ws.lock():
        q = ws.read_state(QUEUE, {"next": 1, "items": []})
        taken = {i["id"] for i in q["items"]} | {p.stem for d in (ws.base, ws.annotated) if d.is_dir() for p in d.glob("*.json")}
        new = []
        for (text, ctx, src), sc in zip(cleaned, scores):
            while f"a{q['next']:06d}" in taken:
                q["next"] += 1
            eid = f"a{q['next']:06d}"
            q["next"] += 1
            taken.add(eid)
            item = {"id": eid, "text": text, "context": ctx, "source": src, "added": now(), "uncertainty": round(float(sc), 4),
                    "double": is_double(eid, double_share)}
            q["items"].append(item)
            new.append(item)
        ws.write_state(QUEUE, q)
    return new


def load_queue(ws: Workspace) -> list[dict]:
    return ws.read_state(QUEUE, {"next": 1, "items": []})["items"]


def get_item(ws: Workspace, eid: str) -> dict | None:
    check_id(eid)
    return next((i for i in load_queue(ws) if i["id"] == eid), None)


def annotators_of(ws: Workspace, item: dict) -> list[str] | None:
    """Who submitted a doubly assigned item (their own files); for a single item None until it is saved."""
    if item["double"]:
        d = ws.double / item["id"]
        return sorted(p.stem for p in d.glob("*.json")) if d.is_dir() else []
    return ["?"] if ws.example_path(item["id"]).is_file() else None


def open_items(ws: Workspace, user: str | None = None, *, limit: int = 200) -> list[dict]:
    """Items still needing an annotation (from ``user``), most uncertain first. Whether an item is done
    is read from the example files themselves, so the queue file is written only when items are added."""
    out = []
    for i in load_queue(ws):
        who = annotators_of(ws, i)
        if i["double"]:
            if len(who) >= 2 or (user is not None and user in who):
                continue
        elif who is not None:
            continue
        out.append(i)
    out.sort(key=lambda i: (i["uncertainty"], i["id"]))
    return out[:limit]


def rescore(ws: Workspace, scorer: Callable[[str, dict | None], float]) -> int:
    """Recompute every open item's uncertainty (after a retraining)."""
    items = open_items(ws, limit=10**9)
    scores = {i["id"]: round(float(scorer(i["text"], i["context"])), 4) for i in items}
    with ws.lock():
        q = ws.read_state(QUEUE, {"next": 1, "items": []})
        for i in q["items"]:
            if i["id"] in scores:
                i["uncertainty"] = scores[i["id"]]
        ws.write_state(QUEUE, q)
    return len(scores)


def require_item(ws: Workspace, eid: str) -> dict:
    item = get_item(ws, eid)
    if item is None:
        raise NotFound(f"no queue item {eid!r}")
    return item

