"""h2sl interop: read and write h2sl's annotated-instruction XML (the adcg-branch format).

An h2sl file holds ``<instruction text=...>``, a ``<world>`` of ``<object id object_type position ...>``
and nested phrases (``<VP>``, ``<NP>``, ``<PP>`` ...) each with a ``<grounding_set>`` and word elements
(``<VB text=... order=...>``). Grounding symbols become our generic ``symbols`` layer as
``kind(arg,...)`` strings with the attributes in a fixed order per kind (``KINDS``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from ..errors import CorpusError
from .corpus import Context, Entry, write_corpus_files
from .symbols import Symbol
from .tree import Phrase, Word

# symbol kind -> the XML attributes that make its arguments, in order: every grounding type h2sl's
# Grounding_Set::from_xml reads (adcg branch), the rule_* symbols of its grammar-based ADCG included
KINDS: dict[str, tuple[str, ...]] = {
    "object": ("id",),
    "region": ("spatial_relation_type", "object_id"),
    "constraint": ("constraint_type", "payload", "reference", "reference_relation"),
    "spatial_relation": ("spatial_relation_type",),
    "object_type": ("object_type",),
    "index": ("value",),
    "number": ("value",),
    "object_color": ("object_color_type",),
    "object_property": ("object_type", "spatial_relation_type", "index"),
    "container_type": ("container_type",),
    "container": ("container_type", "object_ids"),
    "region_container": ("spatial_relation_type", "container_type", "object_ids"),
    "abstract_container": ("object_type", "number", "index", "object_color"),
    "region_abstract_container": ("spatial_relation_type", "object_type", "number", "index", "object_color"),
    "rule_object_type": ("object_type",),
    "rule_container_type": ("container_type",),
    "rule_object_color": ("object_color",),
    "rule_spatial_relation": ("spatial_relation",),
    "rule_constraint_type": ("constraint_type",),
    "rule_constraint_payload_type": ("constraint_payload_type",),
    "rule_constraint_reference_type": ("constraint_reference_type",),
    "rule_index": ("index",),
    "rule_number": ("number",),
}
# other spellings h2sl files use for the same attribute (older writers, nested forms)
ALIASES: dict[tuple[str, str], tuple[str, ...]] = {
    ("object_color", "object_color_type"): ("object_color",),
    ("region_container", "spatial_relation_type"): ("region_container_type",),
    ("region_abstract_container", "spatial_relation_type"): ("region_abstract_container_type",),
}
# the part of a symbol h2sl writes as a child element: region_container holds its <container>
NESTED: dict[str, tuple[str, tuple[str, ...]]] = {"region_container": ("container", ("container_type", "object_ids"))}
LIST_ATTRS = {"object_ids"}  # comma-separated object ids, kept as a set: sorted, joined by "+"
OBJECT_ATTRS = ("id", "object_type", "object_color", "position", "orientation", "linear_velocity", "angular_velocity")


def _value(el: ET.Element, kind: str, a: str) -> str | None:
    for name in (a, *ALIASES.get((kind, a), ())):
        if name in el.attrib:
            return el.attrib[name]
    for c in el:  # a nested form (<region_container><container .../></region_container>)
        for name in (a, *ALIASES.get((c.tag, a), ())):
            if name in c.attrib:
                return c.attrib[name]
    return None


def _symbol(el: ET.Element, where: str) -> Symbol:
    if el.tag not in KINDS:
        raise CorpusError(
            f"{where}: element <{el.tag}> in a grounding_set is a symbol type this importer does not support "
            f"(supported: {', '.join(KINDS)}); remove it or extend toolkit/nlu/h2sl.py KINDS"
        )
    args = []
    for a in KINDS[el.tag]:
        v = _value(el, el.tag, a)
        if v is None:
            raise CorpusError(f"{where}: element <{el.tag}> lacks attribute '{a}'")
        v = v.strip()
        if a in LIST_ATTRS:
            ids = sorted(x.strip() for x in v.split(",") if x.strip())
            if not ids or any(ch in x for x in ids for ch in "()+"):
                raise CorpusError(f"{where}: element <{el.tag}> attribute '{a}' = {v!r} is not a list of object ids")
            v = "+".join(ids)
        if not v or any(ch in v for ch in "(),"):
            raise CorpusError(f"{where}: element <{el.tag}> attribute '{a}' = {v!r} cannot be a symbol argument")
        args.append(v)
    return (el.tag, *args)


def _emit_symbol(parent: ET.Element, s: Symbol) -> None:
    kind, args = s[0], dict(zip(KINDS[s[0]], s[1:]))
    vals = {a: (v.replace("+", ",") if a in LIST_ATTRS else v) for a, v in args.items()}
    nested = NESTED.get(kind)
    own = {a: v for a, v in vals.items() if not nested or a not in nested[1]}
    el = ET.SubElement(parent, kind, own)
    if nested:
        ET.SubElement(el, nested[0], {a: vals[a] for a in nested[1]})


def _phrase(el: ET.Element, path: str, groundings: dict, where: str) -> Phrase:
    kids: list = []
    syms: set[Symbol] = set()
    k = 0
    for c in el:
        if c.tag == "grounding_set":
            for s in c:
                syms.add(_symbol(s, f"{where}: <{el.tag}> at phrase {path}"))
            continue
        if "text" in c.attrib and len(c) == 0:
            kids.append(Word(c.tag, c.attrib["text"].lower()))
        else:
            kids.append(_phrase(c, f"{path}.{k}", groundings, where))
        k += 1
    if not kids:
        raise CorpusError(f"{where}: phrase <{el.tag}> at {path} has no words or phrases")
    groundings[path] = {"symbols": frozenset(syms)}
    return Phrase(el.tag, tuple(kids))


def read_h2sl(path: str | Path) -> Entry:
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise CorpusError(f"{path}: not well-formed XML: {e}") from None
    ins = root.find("instruction")
    if ins is None or "text" not in ins.attrib:
        raise CorpusError(f"{path}: no <instruction text=...> element")
    world = root.find("world")
    objects = []
    for o in world if world is not None else []:
        if o.tag != "object":
            raise CorpusError(f"{path}: element <{o.tag}> in <world> is not supported (only <object>)")
        if "id" not in o.attrib:
            raise CorpusError(f"{path}: an <object> in <world> has no id")
        d = {"id": o.attrib["id"], "type": o.attrib.get("object_type", "")}
        for a in ("position", "orientation"):
            if a in o.attrib:
                try:
                    d[a] = [float(v) for v in o.attrib[a].split(",")]
                except ValueError:
                    raise CorpusError(f"{path}: object {d['id']!r}: {a}={o.attrib[a]!r} is not comma-separated numbers") from None
        for a in ("object_color", "linear_velocity", "angular_velocity"):
            if a in o.attrib:
                d[a] = o.attrib[a]
        objects.append(d)
    phrases = [c for c in root if c.tag not in ("instruction", "world")]
    if len(phrases) != 1:
        raise CorpusError(f"{path}: expected one root phrase element after <world>, found {len(phrases)}")
    groundings: dict = {}
    tree = _phrase(phrases[0], "0", groundings, str(path))
    ctx = Context(objects=tuple(objects))
    return Entry(path.stem, ins.attrib["text"].lower(), tree, ctx, groundings, {"kind": "h2sl", "file": path.name}, str(path))


def is_instruction_file(p: Path) -> bool:
    """h2sl folders also hold a feature set and a symbol dictionary (any name): only files whose root
    has an <instruction> are examples."""
    try:
        for _ev, el in ET.iterparse(p, events=("start",)):
            if el.tag != "root":
                return el.tag == "instruction"
    except ET.ParseError:
        return True  # let read_h2sl name the error
    return False


def import_dir(d: str | Path) -> list[Entry]:
    d = Path(d)
    if not d.is_dir():
        raise CorpusError(f"{d}: not a directory of h2sl *.xml files")
    files = sorted(p for p in d.glob("*.xml") if is_instruction_file(p))
    if not files:
        raise CorpusError(f"{d}: no h2sl instruction *.xml files")
    return [read_h2sl(p) for p in files]


def to_xml(e: Entry) -> str:
    if "symbols" not in e.layers():
        raise CorpusError(f"{e.path or e.id}: only corpora with a generic 'symbols' layer export to h2sl")
    root = ET.Element("root")
    ET.SubElement(root, "instruction", text=e.text)
    w = ET.SubElement(root, "world", time="0")
    for o in e.context.objects:
        attrs = {"id": o["id"], "object_type": o.get("type", "")}
        attrs["object_color"] = o.get("object_color", "na")
        for a in ("position", "orientation"):
            if a in o:
                attrs[a] = ",".join(f"{v:g}" for v in o[a])
        for a in ("linear_velocity", "angular_velocity"):
            if a in o:
                attrs[a] = o[a]
        ET.SubElement(w, "object", attrs)

    def emit(parent: ET.Element, p: Phrase, path: str) -> None:
        el = ET.SubElement(parent, p.label)
        gs = ET.SubElement(el, "grounding_set")
        for s in sorted(e.groundings.get(path, {}).get("symbols", ())):
            _emit_symbol(gs, s)
        for i, c in enumerate(p.children):
            if isinstance(c, Word):
                ET.SubElement(el, c.pos, text=c.text, order=str(i))
            else:
                emit(el, c, f"{path}.{i}")

    emit(root, e.tree, "0")
    ET.indent(root, "  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def export_dir(entries: list[Entry], out: str | Path, *, command: str = "aptk corpus export-h2sl",
               force: bool = False) -> int:
    """Each entry as ``ID.xml`` in ``out``; another's file of such a name is refused (``write_corpus_files``)."""
    return write_corpus_files(out, {f"{e.id}.xml": to_xml(e) for e in entries}, command=command, force=force)
