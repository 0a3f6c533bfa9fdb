"""YAML loading that remembers where each value came from, so errors can name the line."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

Path_ = tuple[Any, ...]


class Loader(yaml.SafeLoader):
    """SafeLoader where only true/false are booleans (YAML 1.1 would read ``on:`` and ``no`` as bools)."""


Loader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:bool"] for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
for _first in "tTfF":
    Loader.add_implicit_resolver("tag:yaml.org,2002:bool", __import__("re").compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list(_first))


def safe_load(text: str) -> Any:
    """``yaml.safe_load`` with YAML 1.2-style booleans; use this for every project YAML file."""
    return yaml.load(text, Loader=Loader)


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


def _walk(node: yaml.Node, path: Path_, lines: dict[Path_, int]) -> None:
    lines.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            key = k.value
            lines[path + (key,)] = k.start_mark.line + 1
            _walk(v, path + (key,), lines)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            lines[path + (i,)] = v.start_mark.line + 1
            _walk(v, path + (i,), lines)


def load_located(text: str, source: str) -> Located:
    """Parse YAML (JSON is YAML too); raise ``yaml.YAMLError`` on syntax errors."""
    node = yaml.compose(text, Loader=Loader)
    data = safe_load(text)
    lines: dict[Path_, int] = {}
    if node is not None:
        _walk(node, (), lines)
    return Located(data, lines, source)


def load_located_file(path: str | Path) -> Located:
    path = Path(path)
    return load_located(path.read_text(encoding="utf-8"), str(path))


def bundled_or_path(name_or_path: str | Path, folder: Path) -> Path:
    """A bundled ``folder/NAME.yaml`` when given a bare name that exists there, else the path as given."""
    s = str(name_or_path)
    path = Path(s)
    if not path.suffix and (folder / f"{s}.yaml").is_file():
        return folder / f"{s}.yaml"
    return path
