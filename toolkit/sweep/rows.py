"""Sweep rows: one Parquet file per finished episode, ``rows/KEY.parquet``, written atomically.

A row is on disk whole or not at all, and its name is its key, so a sweep killed at any moment has lost
only the episodes in flight and a rerun never writes one twice. ``results.parquet`` is the rows folder
compacted into one file at the end of a run; the ``rows/`` folder itself reads as one table too
(pandas ``read_parquet(dir)``, polars ``scan_parquet('rows/*.parquet')``, DuckDB ``read_parquet``).
Columns: docs/scale.md.
"""

from __future__ import annotations

import json
import os
from functools import lru_cache
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ..atomic import atomic_path
from ..replay.metrics import TABLE1_KEYS
from .spec import Episode

ROWS = "rows"
LOGS = "logs"
RESULTS = "results.parquet"

SCHEMA = pa.schema(
    [
        ("key", pa.string()),
        ("kind", pa.string()),
        ("source", pa.string()),
        ("family", pa.string()),
        ("world", pa.string()),
        ("world_seed", pa.int64()),
        ("dataset", pa.string()),
        ("mode", pa.string()),
        ("seed", pa.int64()),
        ("varied_json", pa.string()),
        ("config_json", pa.string()),
        ("clock", pa.string()),
    ]
    + [(k, pa.bool_() if k.endswith("_success") else pa.float64()) for k in TABLE1_KEYS]
    + [
        ("both_success", pa.bool_()),
        ("cycles", pa.int64()),
        ("detections", pa.int64()),
        ("behaviors_json", pa.string()),
        ("tasks_json", pa.string()),
        ("counts_json", pa.string()),
        ("stages_json", pa.string()),
        ("detectors_json", pa.string()),
        ("sim_time_s", pa.float64()),
        ("wall_s", pa.float64()),
        ("cpu_s", pa.float64()),
        ("host", pa.string()),
        ("pid", pa.int64()),
        ("started_utc", pa.string()),
        ("error", pa.string()),
        ("error_type", pa.string()),
        ("log", pa.string()),
        ("content_hash", pa.string()),
        ("world_hash", pa.string()),
        ("models", pa.string()),
        ("aptk_version", pa.string()),
    ]
)
# Fields that depend on where and when an episode ran, not on what it computed.
PLACE_FIELDS = ("wall_s", "cpu_s", "host", "pid", "started_utc")
# Fields measured with this machine's wall clock whatever clock the closed loop charges: per-stage timings.
WALL_FIELDS = ("stages_json", "behavior_inference_s_per_world")


@lru_cache(maxsize=1)
def aptk_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("aptk")
    except PackageNotFoundError:
        return "unknown"


def _base(ep: Episode) -> dict[str, Any]:
    return {
        "key": ep.key,
        "kind": ep.kind,
        "source": ep.source,
        "family": ep.family,
        "world_seed": ep.world_seed,
        "dataset": ep.dataset,
        "mode": ep.mode,
        "seed": ep.seed,
        "varied_json": json.dumps(ep.varied, sort_keys=True),
        "content_hash": ep.content_hash,
        "log": f"{LOGS}/{ep.key}.log",
        "aptk_version": aptk_version(),
    }


def row_from_entry(ep: Episode, entry: dict[str, Any], *, world_hash: str) -> dict[str, Any]:
    """The row of a finished episode from its result entry (the same entry ``aptk run --json`` writes)."""
    from .keys import models_version

    t1 = entry["table1"]
    row = _base(ep)
    for k in TABLE1_KEYS:
        v = t1.get(k)
        row[k] = None if v is None else (bool(v) if k.endswith("_success") else float(v))
    counts = entry.get("counts", {})
    cfg = entry.get("config", {})
    row.update(
        world=entry.get("source", {}).get("world") or "",
        config_json=json.dumps(cfg, sort_keys=True),
        clock=str(cfg.get("compute", "measured")),
        both_success=bool(t1.get("first_task_success") and t1.get("second_task_success")),
        cycles=int(counts.get("cycles", counts.get("frames_processed", 0))),
        detections=int(t1.get("total_detected_objects") or 0),
        behaviors_json=json.dumps(
            [[t.get("behavior"), t.get("chosen_target"), t.get("success")] for t in entry.get("tasks", [])]
        ),
        tasks_json=json.dumps(entry.get("tasks", [])),
        counts_json=json.dumps(counts, sort_keys=True),
        stages_json=json.dumps(entry.get("stages", {}), sort_keys=True),
        detectors_json=json.dumps(entry.get("detectors", [])),
        sim_time_s=counts.get("sim_time_s"),
        world_hash=world_hash,
        models=models_version(),
    )
    return row


def error_row(ep: Episode, err: BaseException) -> dict[str, Any]:
    row = _base(ep)
    row.update(
        error=f"{type(err).__name__}: {err}",
        error_type=type(err).__name__,
        config_json=json.dumps(ep.config, sort_keys=True),
        world="",
    )
    return row


def write_row(sweep_dir: Path, row: dict[str, Any]) -> Path:
    path = sweep_dir / ROWS / f"{row['key']}.parquet"
    table = pa.Table.from_pylist([row], schema=SCHEMA)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, compression="zstd")
    return path


def write_log(sweep_dir: Path, key: str, text: str) -> Path:
    """The episode's log, renamed into place whole (a kill never leaves half of one) but not fsync'ed:
    the row is what must survive a power loss; its log is a diagnostic (two fsyncs would double the
    per-episode bookkeeping)."""
    path = sweep_dir / LOGS / f"{key}.log"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


def row_files(sweep_dir: Path) -> list[Path]:
    d = sweep_dir / ROWS
    return sorted(p for p in d.glob("*.parquet") if not p.name.startswith(".")) if d.is_dir() else []


def done_keys(sweep_dir: Path) -> set[str]:
    return {p.stem for p in row_files(sweep_dir)}


def read_rows(sweep_dir: Path, columns: list[str] | None = None) -> pa.Table:
    """Every finished row of the sweep (the rows folder, not the compacted file, is the truth)."""
    files = row_files(sweep_dir)
    if not files:
        return SCHEMA.empty_table() if columns is None else SCHEMA.empty_table().select(columns)
    import pyarrow.dataset as pds

    return pds.dataset([str(p) for p in files], schema=SCHEMA, format="parquet").to_table(columns=columns)


def failed_keys(sweep_dir: Path) -> set[str]:
    t = read_rows(sweep_dir, ["key", "error"])
    return {k for k, e in zip(t.column("key").to_pylist(), t.column("error").to_pylist()) if e is not None}


def compact(sweep_dir: Path, keys: set[str] | None = None) -> Path:
    """``results.parquet``: the rows in one file, sorted by key; rewritten whole, atomically.

    With ``keys`` (the spec's episodes) only their rows go in: rows an earlier spec left in the folder
    stay in ``rows/`` (never deleted, reused if a spec asks for them again) but are not this spec's result.
    """
    t = read_rows(sweep_dir)
    if keys is not None and t.num_rows:
        import pyarrow.compute as pc

        t = t.filter(pc.is_in(t.column("key"), value_set=pa.array(sorted(keys), pa.string())))
    t = t.sort_by("key") if t.num_rows else t
    path = sweep_dir / RESULTS
    with atomic_path(path) as tmp:
        pq.write_table(t, tmp, compression="zstd")
    return path
