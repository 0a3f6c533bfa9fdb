"""Export of the corpus that trains (approved annotations, optionally with the base) as JSONL and as
h2sl XML, and import of both back.

JSONL is one corpus document per line, exactly as stored: the round trip is lossless. h2sl XML has one
generic symbol vocabulary, so the three layers are written with h2sl's own kinds, one layer per kind:
perception ``c`` -> ``<object_type object_type=c>``; annotation ``exists(c)``, ``rel(c,d)``,
``region(rel,c)`` -> ``<object_property object_type=c spatial_relation_type=exists|rel index=-|d|region>``;
behavior ``object(id)`` -> ``<object id>``, ``region(rel,id)`` -> ``<region>``, ``type(id)`` ->
``<constraint constraint_type=type payload=id reference=- reference_relation=->``. The world goes in
``<world>``; on import a world whose objects are exactly a corpus world's becomes that world again
(hypothesized flags and class swaps of a context travel in JSONL only).
"""

from __future__ import annotations

import json
from pathlib import Path

from ..atomic import write_json_atomic, write_text_atomic
from ..classes import BEHAVIOR_TYPES
from ..errors import CorpusError
from ..nlu.corpus import Context, Entry, context_world, entry_from_json
from ..nlu.h2sl import import_dir, to_xml
from .check import validate_doc
from .ops import status_of
from .propose import corpus_worlds
from .store import ANNOTATED_KIND, AnnotateError, Index, Workspace, check_id

DASH = "-"


def exported_docs(index: Index, *, include_base: bool = False) -> list[dict]:
    ok = {"approved"} | ({"base"} if include_base else set())
    return [d for d, _e in index.docs() if status_of(d) in ok]


def export_jsonl(index: Index, *, include_base: bool = False) -> bytes:
    return "".join(json.dumps(d, sort_keys=True) + "\n" for d in exported_docs(index, include_base=include_base)).encode("utf-8")


def import_jsonl(ws: Workspace, path: str | Path, *, force: bool = False) -> int:
    """Write each line's document into ``annotated/``; every line is validated before anything is written."""
    path = Path(path)
    docs = []
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        try:
            d = json.loads(line)
        except json.JSONDecodeError as e:
            raise CorpusError(f"{path}:{n}: not valid JSON: {e.msg}") from None
        check_id(d.get("id") if isinstance(d, dict) else None)
        _e, errors, _w = validate_doc(d)
        if errors:
            raise CorpusError(f"{path}:{n}: {errors[0]['message']}" + (f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""))
        docs.append(d)
    return _write_all(ws, docs, force, str(path))


def _write_all(ws: Workspace, docs: list[dict], force: bool, where: str) -> int:
    with ws.lock():
        for d in docs:
            if (ws.base / f"{d['id']}.json").is_file():
                raise AnnotateError(f"{where}: {d['id']!r} is a base example id; base examples come from corpus/source")
            if ws.example_path(d["id"]).is_file() and not force:
                raise AnnotateError(f"{where}: example {d['id']!r} exists in {ws.annotated}; pass --force to replace it")
        for d in docs:
            write_json_atomic(ws.example_path(d["id"]), d)
    return len(docs)


# ---- h2sl ---------------------------------------------------------------------------------------

def _encode(layer: str, s: tuple) -> tuple:
    if layer == "perception":
        return ("object_type", s[0])
    if layer == "annotation":
        if s[0] == "exists":
            return ("object_property", s[1], "exists", DASH)
        if s[0] == "region":
            return ("object_property", s[2], s[1], "region")
        return ("object_property", s[1], s[0], s[2])
    if s[0] == "object":
        return ("object", s[1])
    if s[0] == "region":
        return ("region", s[1], s[2])
    return ("constraint", s[0], s[1], DASH, DASH)


def _decode(s: tuple) -> tuple[str, tuple]:
    k = s[0]
    if k == "object_type":
        return "perception", (s[1],)
    if k == "object_property":
        cls, rel, idx = s[1], s[2], s[3]
        if rel == "exists":
            return "annotation", ("exists", cls)
        if idx == "region":
            return "annotation", ("region", rel, cls)
        return "annotation", (rel, cls, idx)
    if k in ("object", "region"):
        return "behavior", s
    if k == "constraint" and s[1] in BEHAVIOR_TYPES:
        return "behavior", (s[1], s[2])
    raise CorpusError(f"h2sl symbol {s!r} is not one this exporter writes")


def to_h2sl_entry(e: Entry) -> Entry:
    w = context_world(e.context)
    objs = tuple({"id": o.id, "type": o.class_name, "position": list(o.position)} for o in w.objects)
    g = {p: {"symbols": frozenset(_encode(layer, s) for layer, syms in lay.items() for s in syms)} for p, lay in e.groundings.items()}
    return Entry(e.id, e.text, e.tree, Context(objects=objs), g, {"kind": "h2sl"})


def export_h2sl(index: Index, out: str | Path, *, include_base: bool = False) -> int:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    n = 0
    for d in exported_docs(index, include_base=include_base):
        e = entry_from_json(d, d["id"])
        write_text_atomic(out / f"{e.id}.xml", to_xml(to_h2sl_entry(e)))
        n += 1
    return n


def _world_name(objects: tuple[dict, ...]) -> str | None:
    have = sorted((o["id"], o.get("type")) for o in objects)
    for name in corpus_worlds():
        w = context_world(Context(name))
        if sorted((o.id, o.class_name) for o in w.objects) == have:
            return name
    return None


def from_h2sl(d: str | Path) -> list[dict]:
    """Documents (three layers again) from XML files ``export_h2sl`` wrote."""
    docs = []
    for e in import_dir(d):
        g: dict[str, dict[str, set]] = {}
        for p, lay in e.groundings.items():
            g[p] = {"perception": set(), "annotation": set(), "behavior": set()}
            for s in lay.get("symbols", ()):
                layer, sym = _decode(s)
                g[p][layer].add(sym)
        used = {k for lay in g.values() for k, v in lay.items() if v}
        g = {p: {k: v for k, v in lay.items() if k in used} for p, lay in g.items()}
        name = _world_name(e.context.objects)
        ctx = Context(name) if name else e.context
        entry = Entry(Path(e.path).stem, e.text, e.tree, ctx, {p: {k: frozenset(v) for k, v in lay.items()} for p, lay in g.items()},
                      {"kind": ANNOTATED_KIND, "status": "approved", "source": f"h2sl:{Path(e.path).name}"})
        docs.append(entry.to_json())
    return docs


def import_h2sl(ws: Workspace, d: str | Path, *, force: bool = False) -> int:
    docs = from_h2sl(d)
    for doc in docs:
        check_id(doc["id"])
        _e, errors, _w = validate_doc(doc)
        if errors:
            raise CorpusError(f"{d}/{doc['id']}.xml: {errors[0]['message']}")
    return _write_all(ws, docs, force, str(d))
