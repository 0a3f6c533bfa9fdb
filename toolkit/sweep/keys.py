"""Episode keys: what makes two episodes the same episode.

A key hashes the episode's world or dataset content, its config (the RunConfig defaults of this
version plus what the spec sets) and the versions of the trained models. A rerun skips an episode
whose key has a row; anything that would change its result changes its key.

* a bundled world or world file: the file's bytes;
* a generated world: its template and seed plus the source of the generator and of what it checks
  with (``toolkit/sim/*.py``, ``toolkit/classes.py``): the same code and seed give the same world, so
  this stands for its content without generating every world in the driver (the row records the
  generated world's own content hash too);
* a dataset: ``meta/info.json`` (which holds the sha256 of every source log) plus every file's path
  and size;
* models: every file under ``models/nlu`` and ``models/detectors``.
"""

from __future__ import annotations

import hashlib
import json
from functools import lru_cache
from pathlib import Path
from typing import Any
from ..resources import package_dir

_TOOLKIT = package_dir()
KEY_CHARS = 16  # 64 bits: no collision in a sweep of millions of episodes


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def canonical(obj: Any) -> bytes:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str).encode("utf-8")


def tree_hash(paths: list[tuple[str, Path]]) -> str:
    """sha256 over (name, bytes) pairs, sorted by name."""
    h = hashlib.sha256()
    for name, p in sorted(paths):
        h.update(name.encode("utf-8") + b"\0")
        h.update(_sha(p.read_bytes()).encode("ascii"))
    return h.hexdigest()


def model_dirs() -> tuple[Path, Path]:
    from ..nlu.models import DEFAULT_DIR
    from ..perception.bank import DEFAULT_BANK

    return Path(DEFAULT_DIR), Path(DEFAULT_BANK).parent


@lru_cache(maxsize=1)
def models_version() -> str:
    """Hash of the trained models this process would load (language models and detector bank)."""
    files = [(f"{d.name}/{p.relative_to(d)}", p) for d in model_dirs() for p in d.rglob("*") if p.is_file()]
    return tree_hash(files)[:KEY_CHARS]


@lru_cache(maxsize=1)
def generator_version() -> str:
    files = list((_TOOLKIT / "sim").glob("*.py")) + [_TOOLKIT / "classes.py"]
    return tree_hash([(str(p.relative_to(_TOOLKIT)), p) for p in files])[:KEY_CHARS]


def file_content_hash(text: bytes) -> str:
    return _sha(text)[:KEY_CHARS]


def generated_content_hash(template: str, seed: int) -> str:
    return _sha(canonical({"generated": template, "seed": seed, "generator": generator_version()}))[:KEY_CHARS]


def dataset_content_hash(path: Path) -> str:
    """Hash of a dataset directory (cheap: info.json and file sizes, not the frames); ``missing:...``
    when there is none, so the episode still gets a key and fails as an error row."""
    info = path / "meta" / "info.json"
    if not info.is_file():
        return "missing-" + _sha(str(path).encode("utf-8"))[:KEY_CHARS]
    h = hashlib.sha256(info.read_bytes())
    for p in sorted(q for q in path.rglob("*") if q.is_file()):
        h.update(f"{p.relative_to(path)}\0{p.stat().st_size}\0".encode("utf-8"))
    return h.hexdigest()[:KEY_CHARS]


@lru_cache(maxsize=1)
def _defaults() -> dict[str, Any]:
    """This version's RunConfig defaults (read only: hashed, never changed)."""
    from ..config import RunConfig

    return RunConfig().to_dict()


def episode_key(kind: str, content: str, config_set: dict[str, Any], replay: dict[str, Any], models: str) -> str:
    doc = {
        "kind": kind,
        "content": content,
        "defaults": _defaults(),
        "config": config_set,
        "replay": replay,
        "models": models,
    }
    return _sha(canonical(doc))[:KEY_CHARS]
