"""The sweep's progress: a live bar (done, failed, time left) on a terminal, one line per episode otherwise."""

from __future__ import annotations

import sys
import time

from ..progress import progress_enabled


class SweepProgress:
    def __init__(self, total: int, *, quiet: bool = False) -> None:
        self.total, self.quiet = total, quiet
        self.done = self.failed = 0
        self.t0 = time.perf_counter()
        self._bar = None
        if progress_enabled(quiet):
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self._bar = Progress(
                TextColumn("[bold]sweep"),
                BarColumn(bar_width=30),
                MofNCompleteColumn(),
                TextColumn("[red]{task.fields[failed]} failed"),
                TextColumn("elapsed"),
                TimeElapsedColumn(),
                TextColumn("left"),
                TimeRemainingColumn(),
                transient=True,
            )
            self._bar.start()
            self._task = self._bar.add_task("sweep", total=total, failed=0)

    def eta_s(self) -> float | None:
        if not self.done:
            return None
        return (time.perf_counter() - self.t0) / self.done * (self.total - self.done)

    def update(self, label: str, error: str | None, wall_s: float) -> None:
        self.done += 1
        self.failed += error is not None
        if self._bar is not None:
            self._bar.update(self._task, advance=1, failed=self.failed)
        elif not self.quiet:
            eta = self.eta_s()
            left = f", about {eta / 60:.1f} min left" if eta is not None and self.done < self.total else ""
            status = f"FAILED ({error.splitlines()[0][:120]})" if error else "ok"
            print(
                f"[{self.done}/{self.total}, {self.failed} failed{left}] {label}: {status} in {wall_s:.1f} s",
                file=sys.stderr,
                flush=True,
            )

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
