"""``aptk corpus validate``: every check names the file and the field it failed on."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

from ..classes import BEHAVIOR_TYPES, CLASS_NAMES, RELATIONS
from ..errors import AptkError, CorpusError
from .corpus import BASE_DIR, Entry, context_world, entry_from_json
from ..resources import data_path


def _check_schema(d: dict, where: str) -> list[str]:
    try:
        import jsonschema
    except ImportError:  # the structural checks below cover the same ground
        return []
    schema = json.loads((data_path("corpus", "schema.json")).read_text())
    v = jsonschema.Draft202012Validator(schema)
    return [f"{where}: field '{'.'.join(str(p) for p in err.absolute_path) or '(top)'}': {err.message}" for err in v.iter_errors(d)]


def check_entry(e: Entry) -> list[str]:
    errs: list[str] = []
    where = e.path or e.id
    phrases = dict(e.tree.walk())
    layers = e.layers()
    for p in e.groundings:
        if p not in phrases:
            errs.append(f"{where}: field 'groundings.{p}': no phrase at path {p} in the tree (paths: {', '.join(phrases)})")
    for p in phrases:
        for layer in layers:
            if layer not in e.groundings.get(p, {}):
                errs.append(f"{where}: field 'groundings.{p}.{layer}': missing (phrase {phrases[p].label} '{phrases[p].text()}')")
    world = None
    if "behavior" in layers or "symbols" in layers:
        try:
            world = context_world(e.context)
        except AptkError as ex:
            errs.append(f"{where}: field 'context': {ex}")
    ids = {o.id: o.class_name for o in world.objects} if world else {}
    for p, g in e.groundings.items():
        label = phrases[p].label if p in phrases else "?"
        f = f"{where}: field 'groundings.{p}"
        for s in g.get("perception", ()):
            if len(s) != 1 or s[0] not in CLASS_NAMES:
                errs.append(f"{f}.perception': {s!r} is not a class name")
        ann_classes = set()
        for s in g.get("annotation", ()):
            k = s[0]
            if k == "exists" and len(s) == 2 and s[1] in CLASS_NAMES:
                ann_classes.add(s[1])
            elif k == "region" and len(s) == 3 and s[1] in RELATIONS and s[2] in CLASS_NAMES:
                if label != "PP":
                    errs.append(f"{f}.annotation': region {s!r} on a {label}; regions ground prepositional phrases only")
            elif k in RELATIONS and len(s) == 3 and s[1] in CLASS_NAMES and s[2] in CLASS_NAMES:
                pass
            else:
                errs.append(f"{f}.annotation': {s!r} is not exists(class), region(rel,class) or rel(class,class)")
        if "perception" in g and "annotation" in g:
            per = {s[0] for s in g["perception"]}
            if per != ann_classes:
                errs.append(f"{f}': layers disagree: perception {sorted(per)} but annotation says exists({sorted(ann_classes)})")
        if "behavior" in g and world is not None:
            per = {s[0] for s in g.get("perception", ())}
            for s in g["behavior"]:
                k = s[0]
                oid = s[2] if k == "region" and len(s) == 3 else (s[1] if len(s) == 2 else None)
                if k not in ("object", "region", *BEHAVIOR_TYPES) or oid is None or (k == "region" and s[1] not in RELATIONS):
                    errs.append(f"{f}.behavior': {s!r} is not object(id), region(rel,id) or type(id)")
                elif oid not in ids:
                    errs.append(f"{f}.behavior': {s!r} names no object of the context world")
                elif "perception" in g and ids[oid] not in per:
                    errs.append(f"{f}.behavior': {s!r} is a {ids[oid]}, which the perception layer of this phrase does not name")
    root = e.groundings.get("0", {})
    if "behavior" in root:
        bs = [s for s in root["behavior"] if s[0] in BEHAVIOR_TYPES]
        if len(bs) != 1:
            errs.append(f"{where}: field 'groundings.0.behavior': the root needs exactly one behavior type(id), has {len(bs)}")
    if "annotation" in root and any(s[0] == "region" for s in root["annotation"]):
        errs.append(f"{where}: field 'groundings.0.annotation': the root holds exists and relations, not regions")
    return errs


def validate_corpus(path: str | Path | None = None) -> dict:
    p = Path(path) if path else BASE_DIR
    if not p.exists():
        raise CorpusError(f"{p}: no such corpus file or folder")
    files = sorted(p.glob("*.json")) if p.is_dir() else [p]
    if not files:
        raise CorpusError(f"{p}: no *.json corpus files")
    errors: list[str] = []
    seen: dict[str, str] = {}
    cls_count: Counter = Counter()
    rel_count: Counter = Counter()
    verbs: Counter = Counter()
    beh: Counter = Counter()
    for f in files:
        try:
            d = json.loads(f.read_text(encoding="utf-8"))
        except json.JSONDecodeError as ex:
            errors.append(f"{f}:{ex.lineno}: not valid JSON: {ex.msg}")
            continue
        except UnicodeDecodeError as ex:
            errors.append(f"{f}: not a UTF-8 text file ({ex.reason} at byte {ex.start})")
            continue
        schema_errs = _check_schema(d, str(f))
        if schema_errs:
            errors.extend(schema_errs)
            continue
        try:
            e = entry_from_json(d, str(f))
        except AptkError as ex:
            errors.append(str(ex))
            continue
        if e.id in seen:
            errors.append(f"{f}: field 'id': {e.id!r} is also the id of {seen[e.id]}")
        seen[e.id] = str(f)
        errors.extend(check_entry(e))
        root = e.groundings.get("0", {})
        cls_count.update(s[0] for s in root.get("perception", ()))
        rel_count.update(s[0] for s in root.get("annotation", ()) if s[0] in RELATIONS)
        beh.update(s[0] for s in root.get("behavior", ()) if s[0] in BEHAVIOR_TYPES)
        vp = [w.text for _p, ph in e.tree.walk() if ph.label == "VP" for w in ph.words[:1]]
        verbs.update(vp)
    summary = {
        "classes": f"{len(cls_count)}/{len(CLASS_NAMES)}", "relations": f"{len(rel_count)}/{len(RELATIONS)}",
        "verbs": len(verbs), "behaviors": dict(beh),
    }
    missing = [c for c in CLASS_NAMES if c not in cls_count]
    if missing and (p == BASE_DIR):
        summary["classes_missing"] = missing
    return {"files": len(files), "errors": errors, "summary": summary}
