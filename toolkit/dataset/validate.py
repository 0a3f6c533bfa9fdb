"""``aptk dataset validate``: check a dataset against its format (schemas, counts, references, images)."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow.parquet as pq

from .format import FORMAT_NAME, FRAMES_PATH, FRAMES_SCHEMA, INFO_PATH, STREAM_SCHEMAS, SUPPORTED_MAJOR, stream_path


def validate(path: str | Path, *, decode: int = 3) -> list[str]:
    """Problems found (empty: valid). ``decode`` frames from the start, middle and end are decoded."""
    root = Path(path)
    problems: list[str] = []
    ip = root / INFO_PATH
    if not ip.is_file():
        return [f"{ip}: missing (not an aptk dataset)"]
    try:
        info = json.loads(ip.read_text(encoding="utf-8"))
    except ValueError as e:
        return [f"{ip}: not valid JSON: {e}"]
    if info.get("format") != FORMAT_NAME:
        problems.append(f"{ip}: format is {info.get('format')!r}, expected {FORMAT_NAME!r}")
    try:
        if int(str(info.get("format_version", "")).split(".")[0]) != SUPPORTED_MAJOR:
            problems.append(f"{ip}: format_version {info.get('format_version')!r} is not {SUPPORTED_MAJOR}.x")
    except ValueError:
        problems.append(f"{ip}: format_version {info.get('format_version')!r} is not a version")
    for key in ("sources", "profile", "topics", "sync", "streams", "start_ns", "end_ns"):
        if key not in info:
            problems.append(f"{ip}: key {key!r} is missing")
    rows: dict[str, int] = {}
    for stream, meta in (info.get("streams") or {}).items():
        p = root / stream_path(stream)
        if stream not in STREAM_SCHEMAS:
            problems.append(f"{ip}: unknown stream {stream!r}")
            continue
        if not p.is_file():
            problems.append(f"{p}: missing (info.json lists the stream)")
            continue
        try:
            pf = pq.ParquetFile(p)
        except Exception as e:  # noqa: BLE001 - arrow raises several types for broken files
            problems.append(f"{p}: not a readable Parquet file: {e}")
            continue
        schema = pf.schema_arrow
        want = STREAM_SCHEMAS[stream]
        for f in want:
            if f.name not in schema.names:
                problems.append(f"{p}: column {f.name!r} is missing")
            elif not schema.field(f.name).type.equals(f.type):
                problems.append(f"{p}: column {f.name!r} is {schema.field(f.name).type}, expected {f.type}")
        rows[stream] = pf.metadata.num_rows
        if meta.get("rows") != pf.metadata.num_rows:
            problems.append(f"{p}: {pf.metadata.num_rows} rows but info.json says {meta.get('rows')}")
    fp = root / FRAMES_PATH
    if not fp.is_file():
        problems.append(f"{fp}: missing")
        return problems
    frames = pq.read_table(fp)
    for f in FRAMES_SCHEMA:
        if f.name not in frames.column_names:
            problems.append(f"{fp}: column {f.name!r} is missing")
    if problems:
        return problems
    n = frames.num_rows
    if (info.get("sync") or {}).get("frames") != n:
        problems.append(f"{fp}: {n} frames but info.json sync.frames says {(info.get('sync') or {}).get('frames')}")
    for col, stream in (("rgb_row", "rgb"), ("depth_row", "depth"), ("scan_row", "scan"), ("ground_truth_row", "ground_truth")):
        vals = frames.column(col).to_numpy()
        if len(vals) == 0:
            continue
        lim = rows.get(stream, 0)
        bad = ((vals >= lim) | (vals < -1)).sum() if col != "rgb_row" else ((vals >= lim) | (vals < 0)).sum()
        if bad:
            problems.append(f"{fp}: {int(bad)} values of {col} point outside {stream_path(stream)} ({lim} rows)")
    st = frames.column("stamp_ns").to_numpy()
    if len(st) > 1 and (st[1:] <= st[:-1]).any():
        problems.append(f"{fp}: stamp_ns is not strictly increasing")
    if not problems and n and decode:
        from .reader import Dataset

        ds = Dataset.open(root)
        picks = sorted({0, n // 2, n - 1})[:decode]
        for i in picks:
            fr = next(ds.frames(i, i + 1))
            try:
                rgb, depth = fr.rgb, fr.depth
            except Exception as e:  # noqa: BLE001
                problems.append(f"frame {i}: images cannot be decoded: {e}")
                continue
            if rgb.ndim != 3 or rgb.shape[2] != 3 or depth.ndim != 2:
                problems.append(f"frame {i}: rgb {rgb.shape} / depth {depth.shape} have the wrong shape")
    return problems
