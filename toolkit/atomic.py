"""Atomic writes: write into a temporary sibling, then rename, so a crash never leaves half a file.

Guarantees (see docs/reliability.md):

- a file or directory written through ``atomic_path`` is either the old one or the complete new one
  after a crash (temporaries are hidden siblings named ``.NAME.tmp-PID-*`` and cleaned up later);
- the data is fsync'ed before the rename and the parent directory after it, so a power loss after
  the call returned keeps the new version;
- a directory replace moves the old one aside to ``.NAME.old-PID`` first; if the process dies
  between the two renames, ``recover(path)`` (called by every writer before it starts) moves it back.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from .errors import OutputError


# -- durability -----------------------------------------------------------------------------------
def fsync_file(path: str | os.PathLike) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_dir(path: str | os.PathLike) -> None:
    """Make a rename or creation inside ``path`` durable (a no-op where directories cannot be opened)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def fsync_tree(root: Path) -> None:
    """fsync every file and directory below ``root`` (before it is renamed into place)."""
    for d, _dirs, files in os.walk(root):
        for f in files:
            fsync_file(os.path.join(d, f))
        fsync_dir(d)


# -- temporaries of dead writers --------------------------------------------------------------------
def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OverflowError:
        return False
    return True


def _pid_of(name: str, marker: str) -> int | None:
    """The writer's PID in ``.NAME.<marker>-PID`` or ``.NAME.<marker>-PID-random``."""
    rest = name.rsplit(f".{marker}-", 1)[-1]
    head = rest.split("-", 1)[0]
    return int(head) if head.isdigit() else None


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    else:
        try:
            p.unlink()
        except OSError:
            pass


def recover(path: str | os.PathLike) -> None:
    """Undo what a killed writer of ``path`` left: put a moved-aside old version back when ``path`` is
    missing (a crash between the two renames of a replace), remove its temporaries otherwise.
    Only temporaries whose writer process is gone are touched."""
    path = Path(path)
    parent = path.parent
    if not parent.is_dir():
        return
    olds = []
    for p in parent.glob(f".{path.name}.old-*"):
        pid = _pid_of(p.name, "old")
        if pid is not None and not pid_alive(pid):
            olds.append(p)
    if olds and not (path.exists() or path.is_symlink()):
        keep = max(olds, key=lambda p: p.stat().st_mtime)
        os.replace(keep, path)
        fsync_dir(parent)
        olds.remove(keep)
    for p in olds:
        _remove(p)
    for marker in ("tmp", "partial"):
        for p in parent.glob(f".{path.name}.{marker}-*"):
            pid = _pid_of(p.name, marker)
            if pid is not None and not pid_alive(pid):
                _remove(p)


def temp_name(path: Path, marker: str = "tmp") -> str:
    """Prefix of a hidden temporary sibling that names its writer (so a later run can clean it up)."""
    return f".{path.name}.{marker}-{os.getpid()}-"


# -- output paths -----------------------------------------------------------------------------------
def check_output_path(path: str | os.PathLike, *, what: str = "output", is_dir: bool = False, force: bool = True) -> Path:
    """Fail before any work when ``path`` cannot be written: its parent is a file, it is a folder
    where a file goes (or the reverse), it exists and ``force`` is false, or the place is read-only."""
    path = Path(path)
    for anc in [path, *path.parents]:
        if anc.exists():
            break
    else:
        anc = Path(".")
    if anc != path and not anc.is_dir():
        raise OutputError(f"{what} {path}: {anc} is a file, not a folder")
    if path.exists() or path.is_symlink():
        if not is_dir and path.is_dir():
            raise OutputError(f"{what} {path} is a folder; give a file path")
        if is_dir and not path.is_dir():
            raise OutputError(f"{what} {path} exists and is not a folder")
        if not force:
            raise OutputError(f"{what} {path} already exists; pass --force to replace it")
    if anc == path:
        anc = path.parent
    try:  # a probe file says it for sure (root ignores permission bits; read-only mounts, odd file systems)
        fd, probe = tempfile.mkstemp(prefix=temp_name(path, "probe"), dir=anc)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise OutputError(f"{what} {path}: cannot write in {anc}: {e.strerror}") from None
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def normal_mode(path: str | os.PathLike) -> None:
    """mkstemp makes 0600; a result should look like a normally created file (0666 less the umask)."""
    os.chmod(path, 0o666 & ~_umask())


# -- replacing ------------------------------------------------------------------------------------
def replace_dir(tmp: Path, path: Path) -> None:
    """Move a finished directory ``tmp`` to ``path``; an existing one is removed only after the swap.

    ``tmp`` is fsync'ed first. A symlink at ``path`` is replaced by the directory (its target is
    left alone)."""
    fsync_tree(tmp)
    if path.is_symlink():
        path.unlink()
        os.replace(tmp, path)
    elif path.exists():
        old = path.with_name(f".{path.name}.old-{os.getpid()}")
        _remove(old)
        os.replace(path, old)
        os.replace(tmp, path)
        fsync_dir(path.parent)
        _remove(old)
    else:
        os.replace(tmp, path)
    fsync_dir(path.parent)


def replace_file(tmp: Path, path: Path) -> None:
    fsync_file(tmp)
    if path.is_symlink():
        path.unlink()
    os.replace(tmp, path)
    fsync_dir(path.parent)


@contextmanager
def atomic_path(path: str | os.PathLike, *, is_dir: bool = False):
    """Yield a temporary sibling path; on success rename it over ``path``; on failure remove it.

    An existing directory at ``path`` is replaced only once the new one is complete (callers decide
    about ``--force``).
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise OutputError(f"{path}: a parent of it is a file, not a folder") from None
    recover(path)
    if not is_dir and path.is_dir() and not path.is_symlink():
        raise OutputError(f"{path} is a folder; give a file path")
    try:
        if is_dir:
            tmp = Path(tempfile.mkdtemp(prefix=temp_name(path), dir=path.parent))
            os.chmod(tmp, 0o777 & ~_umask())
        else:
            fd, name = tempfile.mkstemp(prefix=temp_name(path), dir=path.parent)
            os.close(fd)
            tmp = Path(name)
            normal_mode(tmp)
    except OSError as e:
        raise OutputError(f"cannot write {path}: {e.strerror}") from None
    try:
        yield tmp
        if is_dir:
            replace_dir(tmp, path)
        else:
            replace_file(tmp, path)
    except OSError as e:
        _remove(tmp)
        err = output_oserror(e)
        if err is None or e.errno not in _WRITE_ERRNOS:
            raise
        raise OutputError(f"cannot write {path}: {os.strerror(e.errno)}; the old version (if any) is unchanged") from None
    except BaseException:
        _remove(tmp)
        raise


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(data)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    write_bytes_atomic(path, text.encode("utf-8"))


def json_text(obj, *, indent: int = 2) -> str:
    """The text ``write_json_atomic`` writes for ``obj``."""
    return json.dumps(obj, indent=indent, sort_keys=False) + "\n"


def write_json_atomic(path: str | os.PathLike, obj, *, indent: int = 2) -> None:
    write_text_atomic(path, json_text(obj, indent=indent))


_WRITE_ERRNOS = {errno.ENOSPC, errno.EROFS, errno.EDQUOT, errno.EFBIG, errno.EACCES, errno.EPERM, errno.EISDIR, errno.ENOTDIR}


def output_oserror(e: OSError) -> OutputError | None:
    """A file-system OSError (one that names a path, or a full or read-only disk) as a one-line
    message; None for others (sockets, subprocesses), which stay tracebacks (they are bugs)."""
    writes = {errno.ENOSPC: "no space left on the device", errno.EROFS: "the file system is read-only",
              errno.EDQUOT: "disk quota exceeded", errno.EFBIG: "file too large"}
    where = e.filename if e.filename is not None else None
    if e.errno in writes:
        return OutputError(f"cannot write {where or 'the output'}: {writes[e.errno]}")
    if where is None:
        return None
    extra = f" -> {e.filename2}" if getattr(e, "filename2", None) else ""
    return OutputError(f"{where}{extra}: {e.strerror or e}")
