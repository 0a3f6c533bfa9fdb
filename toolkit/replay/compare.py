"""Side-by-side Table 1 of result files, with ratios (``aptk compare A.json B.json``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .metrics import PAPER, format_table
from .results import read_results


def columns_of(label: str, doc: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    return [(f"{label}:{r['mode']}" if label else r["mode"].upper(), r["table1"]) for r in doc["runs"]]


def compare(paths: list[str | Path], *, paper: str | None = None) -> str:
    """Table of every run in ``paths``. Two files: ratio B/A per mode both hold; one file: AP/EP."""
    docs = [(Path(p).stem, read_results(p)) for p in paths]
    labels = [stem for stem, _ in docs]
    if len(set(labels)) != len(labels):  # same file names in different folders
        labels = [f"{chr(ord('A') + i)}" for i in range(len(docs))]
    cols: list[tuple[str, dict[str, Any]]] = []
    modes: list[list[str]] = []
    for (stem, doc), label in zip(docs, labels):
        cols += columns_of(label, doc)
        modes.append([r["mode"] for r in doc["runs"]])
    ratios: list[tuple[int, int]] = []
    if len(docs) == 2:
        offset = len(modes[0])
        for j, m in enumerate(modes[1]):
            if m in modes[0]:
                ratios.append((offset + j, modes[0].index(m)))
    elif len(docs) == 1 and "ap" in modes[0] and "ep" in modes[0]:
        ratios.append((modes[0].index("ap"), modes[0].index("ep")))
    if paper:
        for name in (f"AP {paper}", f"EP {paper}"):
            cols.append((f"paper {name.split()[0]}", PAPER[name]))
    return format_table(cols, ratios)


def ap_ep_table(runs: list[dict[str, Any]], *, paper: str | None = None) -> str:
    """The table of one run's entries (``aptk run --mode both``), with AP/EP when both are there."""
    cols = [(r["mode"].upper(), r["table1"]) for r in runs]
    modes = [r["mode"] for r in runs]
    ratios = [(modes.index("ap"), modes.index("ep"))] if "ap" in modes and "ep" in modes else []
    if paper:
        for name in (f"AP {paper}", f"EP {paper}"):
            cols.append((f"paper {name.split()[0]}", PAPER[name]))
    return format_table(cols, ratios)
