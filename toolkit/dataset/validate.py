"""``aptk dataset validate``: check a dataset against its format (schemas, counts, references, images)."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow.parquet as pq

from ..errors import DatasetError
from .format import FORMAT_NAME, FRAMES_PATH, FRAMES_SCHEMA, INFO_PATH, STREAM_SCHEMAS, SUPPORTED_MAJOR, stream_path
from .info import info_problems

MAX_DECODE_PROBLEMS = 20


def validate(path: str | Path, *, decode: int = 3, full: bool = False) -> list[str]:
    """Problems found (empty: valid). ``decode`` frames from the start, middle and end are decoded;
    ``full`` decodes every frame and reads every row group of every stream."""
    root = Path(path)
    ip = root / INFO_PATH
    if not ip.is_file():
        return [f"{ip}: missing (not an aptk dataset)"]
    try:
        info = json.loads(ip.read_text(encoding="utf-8"))
    except ValueError as e:
        return [f"{ip}: not valid JSON: {e}"]
    shape = info_problems(info)
    if shape:
        return [f"{ip}: {p}" for p in shape]
    problems = _check_info(info, ip)
    rows = _check_streams(root, info, ip, problems, full)
    fp = root / FRAMES_PATH
    if not fp.is_file():
        problems.append(f"{fp}: missing")
        return problems
    try:
        frames = pq.read_table(fp)
    except Exception as e:  # noqa: BLE001 - arrow raises several types for broken files
        problems.append(f"{fp}: not a readable Parquet file: {e}")
        return problems
    for f in FRAMES_SCHEMA:
        if f.name not in frames.column_names:
            problems.append(f"{fp}: column {f.name!r} is missing")
    if problems:
        return problems
    n = frames.num_rows
    if n == 0:
        problems.append(f"{fp}: no frames (nothing to replay: the log had no camera, or every frame was dropped; "
                        f"see sync.dropped in {INFO_PATH})")
        return problems
    _check_frame_index(frames, info, rows, fp, problems)
    if not problems and decode:
        _decode_frames(root, n, decode, full, problems)
    return problems


def _check_info(info: dict, ip: Path) -> list[str]:
    problems: list[str] = []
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
    return problems


def _check_streams(root: Path, info: dict, ip: Path, problems: list[str], full: bool) -> dict[str, int]:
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
        for f in STREAM_SCHEMAS[stream]:
            if f.name not in schema.names:
                problems.append(f"{p}: column {f.name!r} is missing")
            elif not schema.field(f.name).type.equals(f.type):
                problems.append(f"{p}: column {f.name!r} is {schema.field(f.name).type}, expected {f.type}")
        rows[stream] = pf.metadata.num_rows
        if meta.get("rows") != pf.metadata.num_rows:
            problems.append(f"{p}: {pf.metadata.num_rows} rows but info.json says {meta.get('rows')}")
        if full:  # every page read back: a damaged page shows here, not mid-replay
            for g in range(pf.metadata.num_row_groups):
                try:
                    pf.read_row_group(g)
                except Exception as e:  # noqa: BLE001
                    problems.append(f"{p}: row group {g} cannot be read: {e}")
    return rows


def _check_frame_index(frames, info: dict, rows: dict[str, int], fp: Path, problems: list[str]) -> None:
    n = frames.num_rows
    if (info.get("sync") or {}).get("frames") != n:
        problems.append(f"{fp}: {n} frames but info.json sync.frames says {(info.get('sync') or {}).get('frames')}")
    for col, stream in (("rgb_row", "rgb"), ("depth_row", "depth"), ("scan_row", "scan"), ("ground_truth_row", "ground_truth")):
        vals = frames.column(col).to_numpy()
        lim = rows.get(stream, 0)
        bad = ((vals >= lim) | (vals < -1)).sum() if col != "rgb_row" else ((vals >= lim) | (vals < 0)).sum()
        if bad:
            problems.append(f"{fp}: {int(bad)} values of {col} point outside {stream_path(stream)} ({lim} rows)")
    st = frames.column("stamp_ns").to_numpy()
    if len(st) > 1 and (st[1:] <= st[:-1]).any():
        problems.append(f"{fp}: stamp_ns is not strictly increasing")


def _decode_frames(root: Path, n: int, decode: int, full: bool, problems: list[str]) -> None:
    from .reader import Dataset

    ds = Dataset.open(root)
    picks = range(n) if full else sorted({0, n // 2, n - 1})[:decode]
    it, k, bad = None, -1, 0
    for i in picks:
        if it is None or not full:
            it, k = ds.frames(i), i - 1
        try:
            while k < i:
                fr = next(it)
                k += 1
            rgb, depth = fr.rgb, fr.depth
        except DatasetError as e:
            bad += 1
            if bad <= MAX_DECODE_PROBLEMS:
                problems.append(str(e) if str(e).startswith("frame ") else f"frame {i}: {e}")
            it = None  # go on after the damaged frame
            continue
        if rgb.ndim != 3 or rgb.shape[2] != 3 or depth.ndim != 2:
            problems.append(f"frame {i}: rgb {rgb.shape} / depth {depth.shape} have the wrong shape")
    if bad > MAX_DECODE_PROBLEMS:
        problems.append(f"... and {bad - MAX_DECODE_PROBLEMS} more frames that cannot be decoded ({bad} in all)")
