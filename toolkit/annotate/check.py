"""Validation of an example before it is saved: the rules of ``aptk corpus validate`` (JSON Schema,
tree, paths, symbols, layer agreement, context world: ``toolkit.nlu.validate.check_entry``) and the
corpus builder's check that the words describe the behavior target (``toolkit.nlu.build.label``).

Each problem is ``{"path", "layer", "message"}`` so the page can show it beside the phrase it concerns.
The builder reads only words of its lexicon; when a tree holds other words its target check cannot
decide and becomes a warning (the models still learn from the example).
"""

from __future__ import annotations

import json
import re
from functools import lru_cache

from ..classes import BEHAVIOR_TYPES
from ..errors import AptkError
from ..nlu import lexicon
from ..nlu.build import label, tokenize
from ..nlu.corpus import Entry, context_world, entry_from_json
from ..nlu.validate import check_entry
from ..resources import data_path

_FIELD = re.compile(r"field 'groundings\.(\d+(?:\.\d+)*)(?:\.(perception|annotation|behavior|symbols))?'")


@lru_cache(maxsize=1)
def _schema_validator():
    import jsonschema

    schema = json.loads((data_path("corpus", "schema.json")).read_text(encoding="utf-8"))
    return jsonschema.Draft202012Validator(schema)


@lru_cache(maxsize=1)
def builder_words() -> frozenset[str]:
    return lexicon.builder_vocabulary()


def _problem(message: str, path: str = "0", layer: str | None = None) -> dict:
    m = _FIELD.search(message)
    if m:
        path, layer = m.group(1), m.group(2) or layer
    return {"path": path, "layer": layer, "message": message}


def root_behavior(e: Entry) -> tuple[str, str] | None:
    bs = [s for s in e.groundings.get("0", {}).get("behavior", ()) if s[0] in BEHAVIOR_TYPES and len(s) == 2]
    return (bs[0][0], bs[0][1]) if len(bs) == 1 else None


def validate_doc(doc: dict) -> tuple[Entry | None, list[dict], list[str]]:
    """(entry or None, errors, warnings) for a corpus document as the page or a file holds it."""
    where = f"example {doc.get('id', '?')!r}" if isinstance(doc, dict) else "example"
    if not isinstance(doc, dict):
        return None, [_problem(f"{where}: must be a JSON object")], []
    errors = []
    for err in _schema_validator().iter_errors(doc):
        field = ".".join(str(p) for p in err.absolute_path) or "(top)"
        errors.append(_problem(f"{where}: field '{field}': {err.message}"))
    if errors:
        return None, errors, []
    try:
        e = entry_from_json(doc, where)
    except AptkError as ex:
        return None, [_problem(str(ex))], []
    errors = [_problem(m) for m in check_entry(e)]
    warnings: list[str] = []
    if tokenize(e.text) != [w.text for w in e.tree.leaves()]:
        errors.append(_problem(f"{where}: field 'tree': its words {e.tree.text()!r} are not the text {e.text!r}; edit the text or the tree"))
    beh = root_behavior(e)
    if beh and not errors and "behavior" in e.layers():
        unknown = sorted({w.text for w in e.tree.leaves()} - builder_words())
        try:
            label(e.tree, context_world(e.context), beh, where)
        except AptkError as ex:
            if unknown:
                warnings.append(f"the corpus builder does not know {', '.join(map(repr, unknown))}, so it cannot check the target: {ex}")
            else:
                errors.append(_problem(f"{ex}", "0", "behavior"))
    return (e if not errors else None), errors, warnings
