"""Result files: JSON with one entry per mode (Table 1 under stable keys, the full RunConfig), and a
Parquet table beside it with one row per entry, readable by pandas, polars or DuckDB. See docs/results.md."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping

from ..atomic import atomic_path
from ..errors import AptkError
from .metrics import TABLE1_KEYS, RunMetrics

if TYPE_CHECKING:
    from ..config import RunConfig
    from ..pipeline.core import Pipeline

FORMAT = "aptk-results/1"


class ResultsError(AptkError):
    """A results file is missing or is not an aptk results file."""


def command_line() -> str:
    return " ".join(["aptk", *sys.argv[1:]]) if sys.argv and sys.argv[0].endswith("aptk") else " ".join(sys.argv)


def run_entry(kind: str, config: "RunConfig", metrics: RunMetrics, pipe: "Pipeline", *, world: str | None = None,
              dataset: str | None = None, counts: Mapping[str, Any] | None = None, **sections: Any) -> dict[str, Any]:
    """One run's entry of a results file (replay, closed loop, live): the mode, where the frames came from
    (``kind``, world, dataset), the full RunConfig, Table 1, the tasks, per-stage timings, the source's
    own ``counts`` and the detectors of each instruction. ``sections`` add source-specific blocks (the
    closed loop's clock) after the config."""
    entry: dict[str, Any] = {
        "mode": config.mode,
        "source": {"kind": kind, "world": world, "dataset": dataset},
        "config": config.to_dict(),
    }
    entry.update(sections)
    entry.update({
        "table1": metrics.table1(),
        "tasks": [t.to_dict() for t in metrics.tasks],
        "stages": pipe.timer.summary(),
        "counts": dict(counts or {}),
        "detectors": [list(i.detectors) for i in pipe.instructions],
    })
    return entry


def results_document(runs: list[dict[str, Any]], *, command: str | None = None) -> dict[str, Any]:
    for r in runs:
        missing = [k for k in TABLE1_KEYS if k not in r.get("table1", {})]
        if missing:
            raise ValueError(f"run entry for mode {r.get('mode')!r} lacks Table 1 keys {missing}")
    return {"format": FORMAT, "command": command if command is not None else command_line(), "runs": runs}


def write_results(path: str | Path, runs: list[dict[str, Any]], *, command: str | None = None) -> tuple[Path, Path]:
    """Write ``path`` (JSON) and ``path`` with suffix .parquet; both atomically. Returns both paths."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    doc = results_document(runs, command=command)
    rows = []
    for r in runs:
        src = r.get("source", {})
        row = {"mode": r["mode"], "source": src.get("kind", ""), "world": src.get("world") or "",
               "dataset": src.get("dataset") or ""}
        for k in TABLE1_KEYS:
            v = r["table1"].get(k)
            row[k] = None if v is None else (bool(v) if k.endswith("_success") else float(v))
        row["config_json"] = json.dumps(r.get("config", {}), sort_keys=True)
        row["tasks_json"] = json.dumps(r.get("tasks", []))
        row["stages_json"] = json.dumps(r.get("stages", {}), sort_keys=True)
        row["command"] = doc["command"]
        rows.append(row)
    text = ("mode", "source", "world", "dataset")
    tail = ("config_json", "tasks_json", "stages_json", "command")
    schema = pa.schema([(k, pa.string()) for k in text]
                       + [(k, pa.bool_() if k.endswith("_success") else pa.float64()) for k in TABLE1_KEYS]
                       + [(k, pa.string()) for k in tail])
    table = pa.Table.from_pylist(rows, schema=schema)
    pq_path = path.with_suffix(".parquet")
    # both files complete before either is renamed, the JSON last: a failed or interrupted write
    # leaves the old pair (a crash between the two renames, a new Parquet beside the old JSON)
    with atomic_path(path) as tmp_json, atomic_path(pq_path) as tmp_pq:
        pq.write_table(table, tmp_pq, compression="zstd")
        Path(tmp_json).write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return path, pq_path


def read_results(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise ResultsError(f"results file not found: {path} (write one with `aptk run ... --json {path}`)")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ResultsError(f"{path}: not JSON ({e.msg} at line {e.lineno}); expected an aptk results file") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or not isinstance(doc.get("runs"), list):
        raise ResultsError(f"{path}: not an aptk results file (expected \"format\": \"{FORMAT}\" and a \"runs\" list)")
    for i, r in enumerate(doc["runs"]):
        if not isinstance(r, dict) or "mode" not in r or not isinstance(r.get("table1"), dict):
            raise ResultsError(f"{path}: runs[{i}] lacks \"mode\" or \"table1\"")
    return doc
