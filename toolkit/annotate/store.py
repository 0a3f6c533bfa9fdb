"""Where an annotation workspace keeps its files, and the one lock every write takes.

A workspace is a corpus folder (``corpus/`` by default)::

    base/*.json            built by ``aptk corpus build`` from corpus/source (read only here)
    annotated/*.json       examples made in the annotation tool (schema aptk-corpus/1, origin kind "annotated")
    annotate/users.json    annotators: name, role, sha256 of their token
    annotate/queue.json    instructions waiting for annotation
    annotate/double/ID/USER.json   each annotator's own version of a doubly annotated example
    annotate/retrain.json  the last retraining: state, figures before and after
    annotate/.lock         the file lock that serializes writes (threads and processes alike)

Every write is a read-check-write under the lock and lands by rename (``toolkit.atomic``), so a reader never
sees half a file and two writers never interleave.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from ..atomic import write_json_atomic
from ..errors import AptkError, CorpusError
from ..nlu.corpus import Entry, entry_from_json

ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,63}$")
USER_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,31}$")
ANNOTATED_KIND = "annotated"


class AnnotateError(AptkError):
    """A request to the annotation tool is malformed or not allowed; ``status`` is its HTTP answer."""

    status = 400


class NotFound(AnnotateError):
    status = 404


class Unauthorized(AnnotateError):
    status = 401


class Forbidden(AnnotateError):
    status = 403


class Invalid(AnnotateError):
    """The example does not validate; ``errors`` are ``{"path", "layer", "message"}`` dicts."""

    status = 422

    def __init__(self, message: str, errors: list[dict]) -> None:
        super().__init__(message)
        self.errors = errors


class Conflict(AnnotateError):
    """A save named a version that is no longer the current one; ``current`` is what is on disk now."""

    status = 409

    def __init__(self, message: str, current: dict | None) -> None:
        super().__init__(message)
        self.current = current


def check_id(eid: str, what: str = "example id") -> str:
    """Ids become file names: only letters, digits, '_' and '-' (no '/', '..' or dots)."""
    if not isinstance(eid, str) or not ID_RE.match(eid):
        raise AnnotateError(f"{what} {eid!r} is not allowed: use 1-64 letters, digits, '_' or '-', starting with a letter or digit")
    return eid


@dataclass(frozen=True)
class Workspace:
    root: Path

    @staticmethod
    def open(root: str | Path | None = None, *, create: bool = True) -> "Workspace":
        from ..nlu.corpus import CORPUS_DIR

        r = Path(root) if root else CORPUS_DIR
        if not r.is_dir():
            raise CorpusError(f"no corpus folder at {r}: expected a folder with base/ (and worlds/), e.g. corpus/")
        ws = Workspace(r.resolve())
        if create:
            ws.annotated.mkdir(exist_ok=True)
            ws.meta.mkdir(exist_ok=True)
        return ws

    @property
    def base(self) -> Path:
        return self.root / "base"

    @property
    def annotated(self) -> Path:
        return self.root / "annotated"

    @property
    def meta(self) -> Path:
        return self.root / "annotate"

    @property
    def double(self) -> Path:
        return self.meta / "double"

    def example_path(self, eid: str) -> Path:
        return self.annotated / f"{check_id(eid)}.json"

    def double_path(self, eid: str, user: str) -> Path:
        return self.double / check_id(eid) / f"{check_id(user, 'user name')}.json"

    @contextmanager
    def lock(self) -> Iterator[None]:
        """Exclusive across threads and processes: each call opens its own descriptor for flock."""
        self.meta.mkdir(exist_ok=True)
        fd = os.open(self.meta / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            yield
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)

    # ---- small JSON state files ----------------------------------------------------------------
    def read_state(self, name: str, default):
        p = self.meta / name
        if not p.is_file():
            return default
        try:
            return json.loads(p.read_text(encoding="utf-8"))
        except json.JSONDecodeError as e:
            raise CorpusError(f"{p}:{e.lineno}: not valid JSON ({e.msg}); restore it from version control") from None

    def write_state(self, name: str, obj) -> None:
        write_json_atomic(self.meta / name, obj, indent=1)


def read_doc(path: Path) -> dict | None:
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise CorpusError(f"{path}:{e.lineno}: not valid JSON: {e.msg}") from None


def version_of(doc: dict | None) -> int:
    """The version a file is at: 0 when it does not exist; base files (built, never edited here) are 1."""
    if doc is None:
        return 0
    origin = doc.get("origin") or {}
    return int(origin.get("version", 1))


def status_of(doc: dict) -> str:
    """base (built from corpus/source), or the review state of an annotated example."""
    o = doc.get("origin") or {}
    return "base" if o.get("kind") != ANNOTATED_KIND else str(o.get("status", "submitted"))


def summary(doc: dict, e: Entry) -> dict:
    """One row of the corpus list: what search and statistics filter and count."""
    from ..classes import BEHAVIOR_TYPES, RELATIONS

    root = e.groundings.get("0", {})
    beh = sorted(s for s in root.get("behavior", ()) if s[0] in BEHAVIOR_TYPES)
    o = doc.get("origin") or {}
    return {
        "id": e.id, "text": e.text, "status": status_of(doc), "kind": o.get("kind", "base"),
        "annotator": o.get("annotator"), "version": version_of(doc), "world": e.context.world,
        "classes": sorted(s[0] for s in root.get("perception", ())),
        "relations": sorted({s[0] for s in root.get("annotation", ()) if s[0] in RELATIONS}),
        "behavior": f"{beh[0][0]}({beh[0][1]})" if beh else None,
        "verbs": [w.text for _p, ph in e.tree.walk() if ph.label == "VP" for w in ph.words[:1]],
        "double": bool(o.get("double")), "review": o.get("review"),
    }


class Index:
    """Every example of the workspace (base and annotated) in memory for listing, search and statistics.

    Refreshed from file modification times, so files written by another process (the CLI, a second
    server) show up: when neither folder changed it rescans at most once a second (2,000 stats are a few
    milliseconds). ``generation`` counts changes so derived figures are computed once per change.
    """

    RESCAN_S = 1.0

    def __init__(self, ws: Workspace) -> None:
        self.ws = ws
        self._files: dict[Path, tuple[int, dict, Entry, dict]] = {}
        self._lock = threading.Lock()  # requests run on a thread pool
        self._sig: tuple | None = None
        self._scanned = 0.0
        self._sorted: list[tuple[dict, Entry, dict]] | None = None
        self.generation = 0
        self._memo: dict[str, tuple[int, object]] = {}

    def _signature(self) -> tuple:
        return tuple(d.stat().st_mtime_ns if d.is_dir() else 0 for d in (self.ws.base, self.ws.annotated))

    def refresh(self) -> None:
        sig = self._signature()
        if sig == self._sig and time.monotonic() - self._scanned < self.RESCAN_S:
            return
        seen = set()
        changed = False
        for d in (self.ws.base, self.ws.annotated):
            if not d.is_dir():
                continue
            with os.scandir(d) as it:
                for de in it:
                    if not de.name.endswith(".json") or de.name.startswith("."):
                        continue
                    p = Path(de.path)
                    seen.add(p)
                    m = de.stat().st_mtime_ns
                    old = self._files.get(p)
                    if old is not None and old[0] == m:
                        continue
                    try:
                        doc = json.loads(p.read_text(encoding="utf-8"))
                        entry = entry_from_json(doc, str(p))
                    except (OSError, json.JSONDecodeError, AptkError):
                        self._files.pop(p, None)  # a broken file is reported by `aptk corpus validate`, not listed
                        continue
                    self._files[p] = (m, doc, entry, summary(doc, entry))
                    changed = True
        for p in list(self._files):
            if p not in seen:
                del self._files[p]
                changed = True
        self._sig, self._scanned = sig, time.monotonic()
        if changed or self._sorted is None:
            self._sorted = sorted(((d, e, s) for _m, d, e, s in self._files.values()), key=lambda x: x[1].id)
            self.generation += 1

    def rows(self) -> list[tuple[dict, Entry, dict]]:
        with self._lock:
            self.refresh()
            return list(self._sorted or [])

    def docs(self) -> list[tuple[dict, Entry]]:
        return [(d, e) for d, e, _s in self.rows()]

    def memo(self, key: str, fn):
        """``fn()`` computed once per index generation."""
        rows = self.rows()
        with self._lock:
            hit = self._memo.get(key)
            if hit is not None and hit[0] == self.generation:
                return hit[1]
            gen = self.generation
        val = fn(rows)
        with self._lock:
            self._memo[key] = (gen, val)
        return val
