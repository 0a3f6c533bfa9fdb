"""YAML loading that remembers where each value came from, so errors can name the line."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

Path_ = tuple[Any, ...]


class Loader(yaml.SafeLoader):
    """SafeLoader where only true/false are booleans (YAML 1.1 would read ``on:`` and ``no`` as bools)."""


if getattr(yaml, "__with_libyaml__", False):  # the same loader over libyaml's parser: several times faster

    class _FastLoader(yaml.CSafeLoader):
        pass
else:  # pragma: no cover - PyYAML without libyaml
    _FastLoader = Loader  # type: ignore[misc]

for _cls in {Loader, _FastLoader}:
    _cls.yaml_implicit_resolvers = {
        k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:bool"] for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }
    for _first in "tTfF":
        _cls.add_implicit_resolver("tag:yaml.org,2002:bool", __import__("re").compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list(_first))


MAX_BYTES = 16 << 20  # a project YAML file (world, config, profile) is a few kB; a bigger one is not ours
MAX_NODES = 2_000_000  # values after alias expansion: bounds a "billion laughs" document


class YAMLTooLarge(yaml.YAMLError):
    """A document beyond the size bounds; ``problem`` says which (a YAMLError, so callers that name
    YAML errors name this one too)."""

    def __init__(self, problem: str) -> None:
        super().__init__(problem)
        self.problem = problem
        self.problem_mark = None


def _expanded_size(node: yaml.Node, memo: dict[int, int], limit: int) -> int:
    """Number of values ``node`` stands for with every alias expanded, stopping early past ``limit``.
    Shared (aliased) nodes are counted from the memo, so this is linear in the document."""
    key = id(node)
    if key in memo:
        return memo[key]
    memo[key] = limit + 1  # a node that contains itself (a recursive alias) is over any limit
    n = 1
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            n += _expanded_size(k, memo, limit) + _expanded_size(v, memo, limit)
            if n > limit:
                break
    elif isinstance(node, yaml.SequenceNode):
        for v in node.value:
            n += _expanded_size(v, memo, limit)
            if n > limit:
                break
    memo[key] = n
    return n


def _compose(text: str) -> tuple[yaml.Node | None, Any]:
    """(node graph, constructed data) of one bounded document."""
    if len(text) > MAX_BYTES:
        raise YAMLTooLarge(f"the document has {len(text)} characters; at most {MAX_BYTES} are read")
    loader = _FastLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None, None
        if _expanded_size(node, {}, MAX_NODES) > MAX_NODES:
            raise YAMLTooLarge(f"its aliases expand to more than {MAX_NODES} values (an alias bomb?)")
        return node, loader.construct_document(node)
    finally:
        loader.dispose()


def safe_load(text: str) -> Any:
    """``yaml.safe_load`` with YAML 1.2-style booleans and bounded size; use this for every project YAML file."""
    return _compose(text)[1]


class Located:
    """Parsed YAML data plus the line (1-based) of every mapping key and sequence item, by path."""

    def __init__(self, data: Any, lines: dict[Path_, int], source: str) -> None:
        self.data = data
        self.lines = lines
        self.source = source

    def where(self, path: Path_) -> str:
        p = tuple(path)
        while p and p not in self.lines:
            p = p[:-1]
        line = self.lines.get(p)
        dotted = ".".join(str(k) if not isinstance(k, int) else f"[{k}]" for k in path).replace(".[", "[")
        loc = f"{self.source}:{line}" if line else self.source
        return f"{loc}: {dotted or '(top level)'}"


def _walk(node: yaml.Node, path: Path_, lines: dict[Path_, int], seen: set[int]) -> None:
    """Lines by path; a node reached again through an alias is not walked again (its paths fall back
    to the alias's line), so the walk is linear in the document whatever its aliases."""
    lines.setdefault(path, node.start_mark.line + 1)
    if id(node) in seen:
        return
    seen.add(id(node))
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            key = k.value
            lines[path + (key,)] = k.start_mark.line + 1
            _walk(v, path + (key,), lines, seen)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            lines[path + (i,)] = v.start_mark.line + 1
            _walk(v, path + (i,), lines, seen)


def load_located(text: str, source: str) -> Located:
    """Parse YAML (JSON is YAML too); raise ``yaml.YAMLError`` on syntax errors and on documents
    beyond the size bounds (``YAMLTooLarge``)."""
    node, data = _compose(text)
    lines: dict[Path_, int] = {}
    if node is not None:
        _walk(node, (), lines, set())
    return Located(data, lines, source)


def read_text_bounded(path: str | Path) -> str:
    """A YAML file's text, refusing files beyond ``MAX_BYTES`` before reading them."""
    path = Path(path)
    size = path.stat().st_size
    if size > MAX_BYTES:
        raise YAMLTooLarge(f"the file has {size} bytes; at most {MAX_BYTES} are read")
    return path.read_text(encoding="utf-8")


def load_located_file(path: str | Path) -> Located:
    path = Path(path)
    return load_located(read_text_bounded(path), str(path))


def bundled_or_path(name_or_path: str | Path, folder: Path) -> Path:
    """A bundled ``folder/NAME.yaml`` when given a bare name that exists there, else the path as given."""
    s = str(name_or_path)
    path = Path(s)
    if not path.suffix and (folder / f"{s}.yaml").is_file():
        return folder / f"{s}.yaml"
    return path
