"""Where the toolkit's data lives: trained models (``models/``), the instruction corpus (``corpus/``) and
sample logs (``logs/``), found through ``importlib.resources`` rather than paths relative to a file.

A lookup ``data_path("models", "nlu")`` tries, in order:

1. ``$APTK_DATA/models/nlu`` when the environment variable ``APTK_DATA`` names a folder holding it (your
   own models or corpus: only the parts you put there are taken from there);
2. the data installed with the package, ``toolkit/_data/models/nlu`` (a built wheel carries ``models/``
   and ``corpus/`` there, see ``setup.py``);
3. the source checkout the package runs from (``models/nlu`` beside ``toolkit/``: an editable install
   or a run from the repository).

When none holds it, the path is where it would be installed (2, or 3 in a checkout), so an error names
a real place and training writes there. ``APTK_DATA`` is read when this module is imported.
"""

from __future__ import annotations

import os
from importlib.resources import files
from pathlib import Path

DATA_ENV = "APTK_DATA"
CACHE_ENV = "APTK_CACHE"
PACKAGED = "_data"  # inside the installed package
PARTS = ("models", "corpus")  # what a wheel carries (logs/ stay in the repository)


def package_dir() -> Path:
    """The installed ``toolkit`` package folder (a real directory: aptk is not installed zipped)."""
    return Path(str(files("toolkit")))


def _packaged_root() -> Path | None:
    root = package_dir() / PACKAGED
    return root if root.is_dir() else None


def _checkout_root() -> Path | None:
    """The repository the package runs from, recognized by its pyproject.toml beside the package."""
    root = package_dir().parent
    return root if (root / "pyproject.toml").is_file() and (root / "models").is_dir() else None


def override_root() -> Path | None:
    v = os.environ.get(DATA_ENV, "").strip()
    return Path(v).expanduser() if v else None


def roots() -> list[Path]:
    """The data roots in lookup order (see the module docstring)."""
    out = [r for r in (override_root(), _packaged_root(), _checkout_root()) if r is not None]
    return out


def data_path(*parts: str) -> Path:
    """The first root holding ``parts`` (e.g. ``"models", "nlu"``), else where it would be installed."""
    for r in roots():
        p = r.joinpath(*parts)
        if p.exists():
            return p
    home = _packaged_root() or _checkout_root() or (package_dir() / PACKAGED)
    return home.joinpath(*parts)


def cache_dir(*parts: str) -> Path:
    """A folder for regenerable files (rendered training sets): ``$APTK_CACHE``, else ``.aptk-cache/`` in a
    source checkout, else the user's cache folder (``$XDG_CACHE_HOME/aptk`` or ``~/.cache/aptk``)."""
    env = os.environ.get(CACHE_ENV, "").strip()
    if env:
        base = Path(env).expanduser()
    elif _checkout_root() is not None:
        base = package_dir().parent / ".aptk-cache"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "aptk"
    return base.joinpath(*parts)


MODELS_DIR = data_path("models")
NLU_MODELS_DIR = data_path("models", "nlu")
DETECTORS_DIR = data_path("models", "detectors")
CORPUS_DIR = data_path("corpus")
LOGS_DIR = data_path("logs")
