"""The instruction corpus: one JSON file per instruction (schema ``aptk-corpus/1``, see docs/corpus.md).

An entry holds the text, a constituency tree, a context (a world under ``corpus/worlds/`` with objects
marked hypothesized, dropped or relabelled) and, per phrase path, grounding sets in the layers
``perception``, ``annotation`` and ``behavior`` (or ``symbols`` for a generic, e.g. h2sl-imported, corpus).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterable

from ..atomic import json_text, write_text_atomic
from ..errors import CorpusError
from ..messages import WorldHypothesis, WorldObject
from ..transforms import Transform
from .symbols import Symbol, format_symbol, parse_symbol
from .tree import Phrase, parse_tree
from ..resources import data_path

SCHEMA = "aptk-corpus/1"
CORPUS_DIR = data_path("corpus")
BASE_DIR = CORPUS_DIR / "base"
WORLDS_DIR = CORPUS_DIR / "worlds"
LAYERS = ("perception", "annotation", "behavior", "symbols")


@dataclass(frozen=True)
class Context:
    """The world a behavior grounding refers to: a corpus world, or objects given inline (h2sl)."""

    world: str | None = None
    predicted: tuple[str, ...] = ()  # object ids hypothesized from language, not seen
    drop: tuple[str, ...] = ()  # object ids absent in this context
    swap: tuple[tuple[str, str], ...] = ()  # class relabelling (from, to) made by augmentation
    objects: tuple[dict, ...] = ()  # inline world (h2sl): {"id", "type", "position", ...}

    def to_json(self) -> dict:
        d: dict[str, Any] = {}
        if self.world:
            d["world"] = self.world
        if self.predicted:
            d["predicted"] = list(self.predicted)
        if self.drop:
            d["drop"] = list(self.drop)
        if self.swap:
            d["swap"] = {a: b for a, b in self.swap}
        if self.objects:
            d["objects"] = [dict(o) for o in self.objects]
        return d

    @staticmethod
    def from_json(d: dict) -> "Context":
        return Context(
            d.get("world"), tuple(d.get("predicted", ())), tuple(d.get("drop", ())),
            tuple(sorted(d.get("swap", {}).items())), tuple(d.get("objects", ())),
        )


@dataclass(frozen=True)
class Entry:
    id: str
    text: str
    tree: Phrase
    context: Context
    groundings: dict[str, dict[str, frozenset[Symbol]]]  # path -> layer -> symbols
    origin: dict = field(default_factory=lambda: {"kind": "base"})
    path: str = ""  # file it was read from, for messages

    @property
    def base_id(self) -> str:
        """The base instruction this entry was made from (itself for a base entry): CV groups."""
        return str(self.origin.get("from", self.id))

    def layer(self, name: str) -> dict[str, frozenset[Symbol]]:
        return {p: g.get(name, frozenset()) for p, g in self.groundings.items()}

    def layers(self) -> set[str]:
        return {k for g in self.groundings.values() for k in g}

    def to_json(self) -> dict:
        return {
            "schema": SCHEMA,
            "id": self.id,
            "text": self.text,
            "tree": self.tree.bracketed(),
            "context": self.context.to_json(),
            "groundings": {
                p: {k: sorted(format_symbol(s) for s in v) for k, v in sorted(g.items())}
                for p, g in sorted(self.groundings.items(), key=lambda kv: [int(x) for x in kv[0].split(".")])
            },
            "origin": self.origin,
        }


def entry_from_json(d: Any, where: str) -> Entry:
    """Read one entry; structural problems raise CorpusError naming the file and field."""
    if not isinstance(d, dict):
        raise CorpusError(f"{where}: a corpus file must hold a JSON object")
    if d.get("schema") != SCHEMA:
        raise CorpusError(f"{where}: field 'schema' is {d.get('schema')!r}; this version reads {SCHEMA!r}")
    for k, kind in (("id", str), ("text", str), ("tree", str), ("groundings", dict)):
        if not isinstance(d.get(k), kind):
            raise CorpusError(f"{where}: field '{k}' is missing or not a {kind.__name__}")
    tree = parse_tree(d["tree"], f"{where}: field 'tree'")
    ctx = d.get("context", {})
    if not isinstance(ctx, dict):
        raise CorpusError(f"{where}: field 'context' must be an object")
    groundings: dict[str, dict[str, frozenset[Symbol]]] = {}
    for p, g in d["groundings"].items():
        if not isinstance(g, dict):
            raise CorpusError(f"{where}: field 'groundings.{p}' must map layer names to symbol lists")
        layers = {}
        for layer, syms in g.items():
            if layer not in LAYERS:
                raise CorpusError(f"{where}: field 'groundings.{p}.{layer}': unknown layer; layers are {', '.join(LAYERS)}")
            if not isinstance(syms, list):
                raise CorpusError(f"{where}: field 'groundings.{p}.{layer}' must be a list of symbols")
            try:
                layers[layer] = frozenset(parse_symbol(str(s)) for s in syms)
            except ValueError as e:
                raise CorpusError(f"{where}: field 'groundings.{p}.{layer}': {e}") from None
        groundings[p] = layers
    origin = d.get("origin", {"kind": "base"})
    return Entry(d["id"], d["text"], tree, Context.from_json(ctx), groundings, origin, where)


def load_entry(path: Path) -> Entry:
    try:
        d = json.loads(Path(path).read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise CorpusError(f"{path}:{e.lineno}: not valid JSON: {e.msg}") from None
    except UnicodeDecodeError as e:
        raise CorpusError(f"{path}: not a UTF-8 text file ({e.reason} at byte {e.start})") from None
    return entry_from_json(d, str(path))


def load_corpus(path: str | Path | None = None) -> list[Entry]:
    """All entries of a corpus directory (default ``corpus/base``), sorted by id."""
    from .heldout import refuse_heldout

    p = Path(path) if path else BASE_DIR
    refuse_heldout(p, "the corpus reader")
    if p.is_file():
        return [load_entry(p)]
    if not p.is_dir():
        raise CorpusError(f"no corpus at {p}: expected a directory of *.json instruction files")
    files = sorted(p.glob("*.json"))
    if not files:
        raise CorpusError(f"{p}: no *.json instruction files")
    return sorted((load_entry(f) for f in files), key=lambda e: e.id)


CORPUS_OUTPUTS = ".aptk-outputs"  # the output list of a corpus folder (no .json suffix: the loaders read *.json)


def write_corpus_files(out_dir: str | Path, files: dict[str, str], *, command: str, force: bool = False,
                       owned: Iterable[str] = ()) -> int:
    """Write ``files`` (name -> text) into ``out_dir``, each atomically. A file of one of those names that
    no aptk corpus command wrote there and that holds something else (an annotator's edit of an imported
    instruction) is refused before anything is written, unless ``force`` (``output_folder``)."""
    from ..output_folder import OutputFolder

    out = Path(out_dir)

    def unchanged(name: str) -> bool:
        p = out / name
        try:
            return p.is_file() and p.read_bytes() == files[name].encode("utf-8")
        except OSError:
            return False

    folder = OutputFolder(out, files, command=command, force=force, list_name=CORPUS_OUTPUTS,
                          unchanged=unchanged, owned=owned)
    for name, text in files.items():
        write_text_atomic(out / name, text)
    folder.wrote(*files)
    return len(files)


def save_corpus(entries: Iterable[Entry], out_dir: str | Path, *, command: str = "aptk corpus",
                force: bool = False, owned: Iterable[str] = ()) -> int:
    """Each entry as ``ID.json`` in ``out_dir`` (``write_corpus_files``)."""
    files = {f"{e.id}.json": json_text(e.to_json()) for e in entries}
    return write_corpus_files(out_dir, files, command=command, force=force, owned=owned)


@lru_cache(maxsize=64)
def _spec(world: str):
    from ..sim.world import load_world

    path = WORLDS_DIR / f"{world}.yaml"
    if not path.is_file():
        raise CorpusError(f"context world {world!r}: no file {path}; worlds are {sorted(p.stem for p in WORLDS_DIR.glob('*.yaml'))}")
    return load_world(path)


def context_world(ctx: Context) -> WorldHypothesis:
    """The world hypothesis a context describes (cached for named worlds)."""
    if ctx.objects:
        objs = []
        for o in ctx.objects:
            pos = tuple(float(v) for v in o.get("position", (0.0, 0.0, 0.0)))
            objs.append(WorldObject(str(o["id"]), str(o.get("type", "")), pos, (0.2, 0.2, 0.2)))
        return WorldHypothesis(tuple(objs))
    return _named_context_world(ctx)


@lru_cache(maxsize=512)
def _named_context_world(ctx: Context) -> WorldHypothesis:
    if not ctx.world:
        raise CorpusError("a context needs a world name or inline objects")
    hyp = _spec(ctx.world).to_hypothesis()
    swap = dict(ctx.swap)
    drop = set(ctx.drop)
    ids = {o.id for o in hyp.objects}
    for oid in (*ctx.predicted, *ctx.drop):
        if oid not in ids:
            raise CorpusError(f"context world {ctx.world!r} has no object {oid!r}")
    objs = tuple(
        replace(o, class_name=swap.get(o.class_name, o.class_name), is_predicted=o.id in ctx.predicted)
        for o in hyp.objects
        if o.id not in drop
    )
    rels = tuple(r for r in hyp.relations if r.subject not in drop and r.reference not in drop)
    return WorldHypothesis(objs, rels, 1.0, hyp.robot_pose if hyp.robot_pose else Transform())
