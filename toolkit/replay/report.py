"""Plain-text lines about a run's result entry, shared by the commands and the demo."""

from __future__ import annotations

from typing import Any, Mapping


def task_lines(entry: Mapping[str, Any]) -> list[str]:
    """One line per task of a result entry: its outcome, time, cycles and target error."""
    out = []
    for i, t in enumerate(entry["tasks"]):
        status = "-" if t.get("success") is None else ("ok" if t["success"] else "FAILED")
        tm = f"{t['time_s']:.1f} s" if t.get("time_s") is not None else "n/a"
        err = f", target error {t['error_m']:.2f} m" if t.get("error_m") is not None else ""
        cycles = t.get("cycles", 0)
        out.append(f"  {entry['mode'].upper()} task {i + 1} {t['text']!r}: {status}, {tm}, {cycles} cycles{err}")
    return out


def print_tasks(entry: Mapping[str, Any]) -> None:
    for line in task_lines(entry):
        print(line)
