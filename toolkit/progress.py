"""Progress display for long work: counts and throughput, quiet under ``--quiet`` and in CI."""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager


def progress_enabled(quiet: bool = False) -> bool:
    return not quiet and os.environ.get("CI", "").lower() not in ("1", "true") and sys.stderr.isatty()


@contextmanager
def progress_bar(description: str, total: float | None = None, *, quiet: bool = False, unit: str = "it"):
    """Yield ``advance(n=1, **fields)``; shows a rich bar with rate when enabled, else does nothing."""
    if not progress_enabled(quiet):
        yield lambda n=1, **fields: None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    columns = [
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn() if total else TextColumn("{task.completed:.0f}"),
        TextColumn("{task.fields[rate]}"),
        TimeElapsedColumn(),
    ]
    with Progress(*columns, transient=True) as prog:
        task = prog.add_task(description, total=total, rate="")

        def advance(n: float = 1, **fields) -> None:
            t = prog.tasks[0]
            el = t.elapsed or 0.0
            rate = f"{(t.completed + n) / el:.1f} {unit}/s" if el > 0 else ""
            extra = " ".join(str(v) for v in fields.values())
            prog.update(task, advance=n, rate=f"{rate} {extra}".strip())

        yield advance
