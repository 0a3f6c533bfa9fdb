"""The write operations on examples (save, review) and the read ones (open for editing, search,
statistics). The CLI, the HTTP layer and the tests call these same functions.

Every example file carries ``origin.version``; a save names the version it edited and is refused with
``Conflict`` (HTTP 409) when the file moved on meanwhile, so no write is lost or silently overwritten.
"""

from __future__ import annotations

import copy
from collections import Counter

from ..atomic import write_json_atomic
from ..classes import BEHAVIOR_TYPES, CLASS_NAMES, RELATIONS
from ..nlu.corpus import SCHEMA
from .check import validate_doc
from .queue import get_item, now
from .store import ANNOTATED_KIND, AnnotateError, Conflict, Forbidden, Index, Invalid, NotFound, Workspace, check_id, read_doc, status_of, version_of
from .users import User

STATUSES = ("submitted", "approved", "rejected")
ENTRY_FIELDS = ("text", "tree", "context", "groundings")


def _is_second(item: dict | None, user: User, current: dict | None, target: str | None) -> bool:
    """A doubly assigned item's save by someone other than its first annotator goes to their own file;
    a reviewer adjudicating (``target="example"``) writes the example itself."""
    if not item or not item.get("double") or current is None:
        return False
    if target == "example" and user.can_review:
        return False
    return (current.get("origin") or {}).get("annotator") != user.name


def open_for_edit(ws: Workspace, user: User, eid: str, target: str | None = None) -> dict:
    """What the editor starts from: the stored document (or None), its version and where a save goes."""
    check_id(eid)
    if (ws.base / f"{eid}.json").is_file():
        return {"id": eid, "doc": read_doc(ws.base / f"{eid}.json"), "version": 1, "target": "base", "item": None}
    item = get_item(ws, eid)
    cur = read_doc(ws.example_path(eid))
    if cur is None and item is None:
        raise NotFound(f"no example or queue item {eid!r}")
    if _is_second(item, user, cur, target):
        own = read_doc(ws.double_path(eid, user.name))
        return {"id": eid, "doc": own, "version": version_of(own), "target": "second", "item": item}
    return {"id": eid, "doc": cur, "version": version_of(cur), "target": "example", "item": item}


def _entry_doc(eid: str, body: dict) -> dict:
    if not isinstance(body, dict):
        raise AnnotateError("the example must be a JSON object with text, tree, context and groundings")
    missing = [k for k in ENTRY_FIELDS if k not in body]
    if missing:
        raise AnnotateError(f"the example lacks field(s) {', '.join(missing)}")
    if body.get("id", eid) != eid:
        raise AnnotateError(f"the example's id {body.get('id')!r} is not the id {eid!r} it is saved under")
    return {"schema": SCHEMA, "id": eid, **{k: copy.deepcopy(body[k]) for k in ENTRY_FIELDS}}


def save_example(ws: Workspace, user: User, eid: str, body: dict, version: int, target: str | None = None) -> dict:
    """Validate and store an annotation; returns the stored document. Raises Invalid or Conflict."""
    check_id(eid)
    if not isinstance(version, int) or isinstance(version, bool) or version < 0:
        raise AnnotateError(f"'version' must be the integer version the edit started from (0 for a new example), not {version!r}")
    doc = _entry_doc(eid, body)
    doc["origin"] = {"kind": ANNOTATED_KIND}
    _entry, errors, warnings = validate_doc(doc)
    if errors:
        raise Invalid(f"example {eid!r} does not validate ({len(errors)} problem(s)); nothing was saved", errors)
    with ws.lock():
        if (ws.base / f"{eid}.json").is_file():
            raise Forbidden(f"{eid!r} is a base example, built from corpus/source by `aptk corpus build`; change it there")
        item = get_item(ws, eid)
        cur = read_doc(ws.example_path(eid))
        if cur is None and item is None and version != 0:
            raise NotFound(f"no example {eid!r}")
        second = _is_second(item, user, cur, target)
        path = ws.double_path(eid, user.name) if second else ws.example_path(eid)
        on_disk = read_doc(path)
        if version_of(on_disk) != version:
            raise Conflict(f"example {eid!r} is at version {version_of(on_disk)}, your edit started from version {version}; "
                           "merge with the current version and save again", on_disk)
        t = now()
        old = (on_disk or {}).get("origin") or {}
        history = list(old.get("history", []))
        history.append({"by": user.name, "at": t, "action": "edit" if on_disk else "create", "version": version + 1})
        doc["origin"] = {
            "kind": ANNOTATED_KIND, "annotator": old.get("annotator", user.name), "annotated_at": old.get("annotated_at", t),
            "edited_by": user.name, "edited_at": t, "version": version + 1, "status": "submitted",
            "double": bool(item and item.get("double")), "source": (item or {}).get("source", old.get("source", "typed")),
            "history": history,
        }
        if second:
            doc["origin"]["annotator"] = user.name
            doc["origin"]["second_of"] = eid
        write_json_atomic(path, doc)
        if item and item.get("double") and not second and doc["origin"]["annotator"] == user.name:
            mine = copy.deepcopy(doc)
            write_json_atomic(ws.double_path(eid, user.name), mine)
    doc["warnings"] = warnings
    return doc


def review(ws: Workspace, user: User, eid: str, action: str, version: int, comment: str = "") -> dict:
    """Approve or reject a submitted example (reviewers only); a rejection needs a comment."""
    if not user.can_review:
        raise Forbidden(f"user {user.name!r} is an annotator; reviewing needs the reviewer role (aptk annotate user add NAME --role reviewer)")
    if action not in ("approve", "reject"):
        raise AnnotateError(f"review action {action!r}: use approve or reject")
    comment = (comment or "").strip()
    if action == "reject" and not comment:
        raise AnnotateError("a rejection needs a comment saying what to fix")
    if len(comment) > 2000:
        raise AnnotateError("a review comment holds at most 2000 characters")
    with ws.lock():
        path = ws.example_path(eid)
        cur = read_doc(path)
        if cur is None:
            raise NotFound(f"no annotated example {eid!r}")
        if version_of(cur) != version:
            raise Conflict(f"example {eid!r} is at version {version_of(cur)}, you reviewed version {version}", cur)
        t = now()
        o = cur["origin"]
        o["status"] = "approved" if action == "approve" else "rejected"
        o["review"] = {"by": user.name, "at": t, "comment": comment}
        o["version"] = version + 1
        o.setdefault("history", []).append({"by": user.name, "at": t, "action": action, "version": version + 1})
        write_json_atomic(path, cur)
    return cur


def versions(ws: Workspace, eid: str) -> dict:
    """The example and every annotator's own version (for the adjudication view)."""
    check_id(eid)
    d = ws.double / eid
    own = {p.stem: read_doc(p) for p in sorted(d.glob("*.json"))} if d.is_dir() else {}
    return {"id": eid, "example": read_doc(ws.example_path(eid)), "annotators": own}


# ---- search and statistics -----------------------------------------------------------------------

def search(index: Index, *, text: str = "", cls: str = "", relation: str = "", behavior: str = "", status: str = "",
           annotator: str = "", limit: int = 500) -> dict:
    rows = []
    q = text.lower().strip()
    total = 0
    for _doc, _e, s in index.rows():
        if q and q not in s["text"].lower() and q != s["id"].lower():
            continue
        if cls and cls not in s["classes"]:
            continue
        if relation and relation not in s["relations"]:
            continue
        if behavior and not (s["behavior"] or "").startswith(behavior + "("):
            continue
        if status and s["status"] != status:
            continue
        if annotator and s["annotator"] != annotator:
            continue
        total += 1
        if len(rows) < limit:
            rows.append(s)
    return {"total": total, "examples": rows}


def _statistics(rows) -> dict:
    cls, rel, verbs, beh, status, who = Counter(), Counter(), Counter(), Counter(), Counter(), Counter()
    for _doc, _e, s in rows:
        cls.update(s["classes"])
        rel.update(s["relations"])
        if s["behavior"]:
            beh[s["behavior"].split("(")[0]] += 1
        verbs.update(s["verbs"])
        status[s["status"]] += 1
        if s["annotator"]:
            who[s["annotator"]] += 1
    return {
        "examples": len(rows), "status": dict(status), "annotators": dict(who),
        "classes": {c: cls.get(c, 0) for c in CLASS_NAMES}, "relations": {r: rel.get(r, 0) for r in RELATIONS},
        "behaviors": {b: beh.get(b, 0) for b in BEHAVIOR_TYPES}, "verbs": dict(verbs.most_common()),
        "coverage": {"classes": f"{sum(1 for c in CLASS_NAMES if cls.get(c))}/{len(CLASS_NAMES)}",
                     "relations": f"{sum(1 for r in RELATIONS if rel.get(r))}/{len(RELATIONS)}", "verbs": len(verbs)},
    }


def statistics(index: Index) -> dict:
    """Coverage of classes, relations, verbs and behaviors, and counts by status and annotator."""
    return index.memo("statistics", _statistics)


def training_docs(index: Index, *, include_submitted: bool = False) -> list[dict]:
    """The examples that train: base ones and approved annotations (and submitted ones when asked)."""
    ok = {"base", "approved"} | ({"submitted"} if include_submitted else set())
    return [doc for doc, _e in index.docs() if status_of(doc) in ok]


__all__ = ["STATUSES", "open_for_edit", "save_example", "review", "versions", "search", "statistics", "training_docs"]
