"""The output folder of a command that writes several files into ``--out`` (``aptk demo``, ``aptk live demo``).

Running the command again into its own folder is the normal case (``make demo`` twice), so it may
replace what an earlier run of a command wrote there: those names are listed in the folder's
``.aptk-outputs.json``. A file or folder of the same name that no aptk command wrote (a user's
``results.json``, a folder made before the list existed) is refused unless ``--force``; files of
other names are never touched. A file that already holds exactly what would be written is not
replaced by anything new, so it is never refused (``unchanged``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Callable, Iterable

from .atomic import check_output_path, write_json_atomic
from .errors import OutputError

LIST_NAME = ".aptk-outputs.json"


class OutputFolder:
    """``names`` are the entries the command will write into ``path``; checked at once, before any work."""

    def __init__(self, path: str | Path, names: Iterable[str], *, command: str, force: bool = False,
                 what: str = "--out", list_name: str = LIST_NAME,
                 unchanged: Callable[[str], bool] | None = None, owned: Iterable[str] = ()) -> None:
        self.path = Path(path)
        self.command = command
        self.what = what
        self.list_name = list_name  # a corpus folder's has no .json suffix: its loaders read *.json
        check_output_path(self.path, what=what, is_dir=True)
        self._written = self._read_list() | set(owned)  # owned: listed by an older record of the command's
        foreign = [n for n in names if self._exists(n) and n not in self._written
                   and not (unchanged is not None and unchanged(n))]
        if len(foreign) > 5:
            foreign = foreign[:5] + [f"{len(foreign) - 5} more"]
        if foreign and not force:
            shown = ", ".join(foreign)
            raise OutputError(f"{what} {self.path} holds {shown}, which no aptk command wrote there; "
                              f"{command} would replace {'it' if len(foreign) == 1 else 'them'}: "
                              "pass --force to allow that, or choose another folder")
        self.path.mkdir(parents=True, exist_ok=True)

    def _exists(self, name: str) -> bool:
        p = self.path / name
        return p.exists() or p.is_symlink()

    def _read_list(self) -> set[str]:
        p = self.path / self.list_name
        if not p.is_file():
            return set()
        try:
            doc = json.loads(p.read_text())
            names = doc["written"]
            if not (isinstance(names, list) and all(isinstance(n, str) for n in names)):
                raise TypeError
        except (OSError, ValueError, KeyError, TypeError):
            return set()  # a damaged list owns nothing: every existing output is then refused without --force
        return set(names)

    def wrote(self, *names: str) -> None:
        """Record names just written (after each one lands, so an interrupted run still owns what it wrote)."""
        if not set(names) - self._written:
            return
        self._written |= set(names)
        write_json_atomic(self.path / self.list_name, {"command": self.command, "written": sorted(self._written)})
