"""``ingest(paths, out, options)``: one run's logs into a dataset directory, streaming and atomic.

One pass over the needed topics: each message is deserialized, checked and turned into a row;
images are encoded in a thread pool (cv2 releases the GIL) while the main thread reads on; rows
go to per-stream Parquet writers in row groups. Then the frame index is built from the small
tables, info.json is written, optionally the MCAP export, and the temporary directory is renamed.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import os
import shutil
import signal
import sys
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from ..dataset.format import FORMAT_NAME, FORMAT_VERSION, FRAMES_PATH, INFO_PATH, MCAP_PATH, WORLD_PATH, stream_path
from ..atomic import replace_dir
from ..errors import IngestError
from ..progress import progress_bar
from . import convert
from .frames import build_frames
from .logs import Run
from .profile import load_profile, resolve_roles
from .sync import SyncPolicy
from .tables import TableWriter

ROLE_STREAM = {
    "rgb": "rgb",
    "depth": "depth",
    "camera_info": "camera_info",
    "odometry": "odometry",
    "tf": "tf",
    "tf_static": "tf",
    "scan": "scan",
}


@dataclass
class IngestOptions:
    profile: str | Path = "husky"
    topics: dict[str, str | None] = field(default_factory=dict)  # role -> topic (None: leave out)
    image_codec: str = "png"
    policy: SyncPolicy = field(default_factory=SyncPolicy)
    salvage: bool = False
    force: bool = False
    mcap: bool = False
    quiet: bool = False
    workers: int = 0  # encoder threads; 0 = one per CPU core
    compression_level: int = 1
    command: list[str] | None = None


@dataclass
class IngestSummary:
    out: Path
    frames: int
    messages: int
    skipped: dict[str, dict[str, int]]
    dropped: dict[str, int]
    bytes_in: int
    seconds: float
    lost_bytes: int
    info: dict

    def lines(self) -> list[str]:
        mb = self.bytes_in / 1e6
        out = [
            f"wrote {self.out}: {self.frames} frames from {self.messages} messages "
            f"({mb:.1f} MB in {self.seconds:.1f} s, {mb / max(self.seconds, 1e-9):.1f} MB/s)"
        ]
        if self.dropped:
            out.append("dropped frames: " + ", ".join(f"{k} {v}" for k, v in self.dropped.items()))
        for s, d in self.skipped.items():
            if d:
                out.append(f"skipped {s} messages: " + ", ".join(f"{k} {v}" for k, v in d.items()))
        if self.lost_bytes:
            out.append(f"salvaged: {self.lost_bytes} bytes of damaged log were lost (see info.json salvage)")
        for note in self.info.get("clocks", {}).get("notes", []):
            out.append(f"note: {note}")
        return out


# -- output directory -------------------------------------------------------------------------
def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _clean_stale(out: Path) -> None:
    """Remove temporaries left by an ingest that was killed (its process is gone)."""
    stale = [*out.parent.glob(f".{out.name}.partial-*"), *out.parent.glob(f".{out.name}.old-*")]
    for p in stale:
        try:
            pid = int(p.name.rsplit("-", 1)[1])
        except ValueError:
            continue
        if not _pid_alive(pid):
            shutil.rmtree(p, ignore_errors=True)


def check_output(out: Path, inputs: list[Path], force: bool) -> None:
    out_abs = out.resolve()
    for p in inputs:
        pa_ = Path(p).resolve()
        if pa_ == out_abs or out_abs in pa_.parents:
            raise IngestError(f"--out {out} would overwrite the input {p}; choose another output directory")
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise IngestError(f"--out {out} exists and is not a directory; remove it or choose another path")
        if not force:
            raise IngestError(f"{out} already exists; pass --force to replace it (the old one is kept until the new one is complete)")
        if any(out.iterdir()) and not (out / INFO_PATH).is_file():
            raise IngestError(f"{out} exists and is not an aptk dataset; --force only replaces datasets, remove it yourself")


class _Terminated(KeyboardInterrupt):
    pass


def _on_term(signum, frame):  # noqa: ARG001
    raise _Terminated()


# -- sources --------------------------------------------------------------------------------------
def _source_files(p: Path) -> list[Path]:
    return sorted(x for x in p.rglob("*") if x.is_file()) if p.is_dir() else [p]


_HASH_WINDOW = 32 << 20  # a multiple of mmap.ALLOCATIONGRANULARITY


def _sha256(path: Path) -> str:
    """sha256 of a file over mmap windows: no copy out of the page cache (hashlib frees the GIL on
    large buffers, so this thread runs beside the reader); each window is unmapped before the next,
    so resident memory stays at one window."""
    import mmap

    h = hashlib.sha256()
    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        if hasattr(mmap, "MAP_SHARED"):  # POSIX: pre-fault the window in one call
            kw: dict = {"flags": mmap.MAP_SHARED | getattr(mmap, "MAP_POPULATE", 0), "prot": mmap.PROT_READ}
        else:
            kw = {"access": mmap.ACCESS_READ}
        off = 0
        while off < size:
            n = min(_HASH_WINDOW, size - off)
            try:
                m = mmap.mmap(f.fileno(), n, offset=off, **kw)
            except (OSError, ValueError):  # not mappable (a pipe, an odd filesystem): plain reads
                f.seek(off)
                while chunk := f.read(8 << 20):
                    h.update(chunk)
                return h.hexdigest()
            with m, memoryview(m) as mv:
                h.update(mv)
            off += n
    return h.hexdigest()


# -- the ingest -----------------------------------------------------------------------------------
def ingest(paths: list[str | Path], out: str | Path, options: IngestOptions | None = None) -> IngestSummary:
    opt = options or IngestOptions()
    if opt.image_codec not in convert.CODECS:
        raise IngestError(f"--image-codec {opt.image_codec!r}: choose one of {', '.join(convert.CODECS)}")
    paths = [Path(p) for p in paths]
    out = Path(out)
    check_output(out, paths, opt.force)
    profile = load_profile(opt.profile)
    run = Run(paths, salvage=opt.salvage)
    topics = {name: t.msgtype for name, t in run.topics.items()}
    total = sum(1 if t.count is None else t.count for t in run.topics.values())
    if not topics or (total == 0 and not opt.salvage):
        raise IngestError(
            f"{', '.join(map(str, paths))}: the log is empty "
            f"({'no topics' if not topics else 'topics ' + ', '.join(sorted(topics)) + ' but no messages'})"
        )
    roles = resolve_roles(topics, profile, opt.topics)
    by_topic = {m.topic: m.role for m in roles.values()}
    for m in roles.values():  # resolve types now: a missing definition is an error before any work
        for c in run.topics[m.topic].conns:
            c.deserializer()

    out.parent.mkdir(parents=True, exist_ok=True)
    _clean_stale(out)
    tmp = out.with_name(f".{out.name}.partial-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    old_handler = None
    if hasattr(signal, "SIGTERM") and _main_thread():
        old_handler = signal.signal(signal.SIGTERM, _on_term)
    try:
        summary = _ingest_into(tmp, out, run, roles, by_topic, profile, opt, paths)
        replace_dir(tmp, out)
        summary.out = out
        return summary
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        if old_handler is not None:
            signal.signal(signal.SIGTERM, old_handler)


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _ingest_into(tmp: Path, out: Path, run: Run, roles, by_topic, profile, opt: IngestOptions, paths) -> IngestSummary:
    t_start = time.perf_counter()
    workers = opt.workers or os.cpu_count() or 2
    writers: dict[str, TableWriter] = {}
    for role, stream in ROLE_STREAM.items():
        if role in roles and stream not in writers:
            writers[stream] = TableWriter(tmp, stream, compression_level=opt.compression_level,
                                          encoded_blobs=stream in ("rgb", "depth") and opt.image_codec != "raw")
    skipped: dict[str, dict[str, int]] = {}
    instructions: list[tuple[int, str]] = []
    gt_rows: list[tuple[int, int, str]] = []
    world_text: str | None = None
    intrinsics: dict | None = None
    stats_extra: dict[str, Any] = {}

    def skip(role: str, reason: str) -> None:
        d = skipped.setdefault(role, {})
        d[reason] = d.get(reason, 0) + 1

    pool = cf.ThreadPoolExecutor(max_workers=workers, thread_name_prefix="aptk-encode")
    hasher = cf.ThreadPoolExecutor(max_workers=1, thread_name_prefix="aptk-sha256")
    files = [(p, f) for p in paths for f in _source_files(p)]
    hashes = [hasher.submit(_sha256, f) for _p, f in files]
    pending: deque = deque()
    max_pending = 3 * workers
    n_msgs = 0
    n_bytes = 0
    read_counts: dict[str, int] = {}

    def drain(limit: int) -> None:
        while len(pending) > limit:
            writer, base, fut, role = pending.popleft()
            try:
                fmt, data, step, scale = fut.result()
            except Exception:  # noqa: BLE001 - a frame cv2 cannot encode is skipped and counted
                skip(role, "encode_error")
                continue
            base.update(format=fmt, data=data, step=step, depth_scale=scale)
            writer.add(base, len(data))

    wanted = sum(run.topics[t].count or 0 for t in by_topic)
    try:
        with progress_bar("ingest", total=wanted or None, quiet=opt.quiet, unit="msg") as advance:
            t_prog = time.perf_counter()
            for conn, log_ns, raw in run.messages(set(by_topic)):
                role = by_topic[conn.topic]
                n_msgs += 1
                read_counts[conn.topic] = read_counts.get(conn.topic, 0) + 1
                n_bytes += len(raw)
                try:
                    msg = conn.deserializer()(raw)
                except IngestError:
                    raise
                except Exception:  # noqa: BLE001 - a message its own type cannot read is malformed
                    skip(role, "deserialize_error")
                    continue
                try:
                    if role in ("rgb", "depth"):
                        w = writers[role]
                        base = {"log_time_ns": log_ns, "header_stamp_ns": convert.stamp_ns(msg.header),
                                "frame_id": convert.frame_id(msg.header)}
                        if conn.msgtype.endswith("CompressedImage"):
                            row = convert.compressed_row(msg, role)
                            row.update(base)
                            fut: cf.Future = cf.Future()
                            fut.set_result((row["format"], row["data"], 0, row["depth_scale"]))
                            base.update(width=row["width"], height=row["height"], encoding=row["encoding"])
                        else:
                            job = convert.image_job(msg, role)
                            owner = raw.obj if isinstance(raw, memoryview) else raw
                            if opt.image_codec == "raw" and len(owner) <= 4 * len(raw):
                                job["copy"] = False  # pins at most a small read chunk until its row group is written
                            base.update(width=job["width"], height=job["height"], encoding=job["encoding"])
                            if opt.image_codec == "raw":  # nothing to encode: no round trip through the pool
                                fut = cf.Future()
                                fut.set_result(convert.encode_image(job, role, "raw"))
                            else:
                                fut = pool.submit(convert.encode_image, job, role, opt.image_codec)
                        pending.append((w, base, fut, role))
                        drain(max_pending)
                    elif role == "odometry":
                        row = convert.odometry_row(msg)
                        row.update(log_time_ns=log_ns, header_stamp_ns=convert.stamp_ns(msg.header),
                                   frame_id=convert.frame_id(msg.header))
                        writers["odometry"].add(row)
                    elif role in ("tf", "tf_static"):
                        for row in convert.tf_rows(msg, role == "tf_static"):
                            row["log_time_ns"] = log_ns
                            writers["tf"].add(row)
                    elif role == "scan":
                        row = convert.scan_row(msg)
                        row.update(log_time_ns=log_ns, header_stamp_ns=convert.stamp_ns(msg.header),
                                   frame_id=convert.frame_id(msg.header))
                        writers["scan"].add(row, 8 * len(row["ranges"]))
                    elif role == "camera_info":
                        row = convert.camera_info_row(msg)
                        row.update(log_time_ns=log_ns, header_stamp_ns=convert.stamp_ns(msg.header),
                                   frame_id=convert.frame_id(msg.header))
                        writers["camera_info"].add(row)
                        if intrinsics is None and row["k"][0] > 0:
                            k = row["k"]
                            intrinsics = {"width": row["width"], "height": row["height"], "fx": k[0], "fy": k[4],
                                          "cx": k[2], "cy": k[5], "distortion_model": row["distortion_model"],
                                          "d": row["d"], "frame_id": row["frame_id"]}
                    elif role == "instruction":
                        instructions.append((log_ns, str(msg.data)))
                    elif role == "ground_truth":
                        text = str(msg.data)
                        st = convert.ground_truth_stamp(text)
                        gt_rows.append((log_ns, st if st is not None else -1, text))
                    elif role == "world":
                        world_text = str(msg.data)
                except convert.Malformed as e:
                    skip(role, e.reason)
                    stats_extra.setdefault("malformed_examples", {}).setdefault(role, f"{e.reason}: {e.detail}")
                    continue
                except (AttributeError, TypeError, ValueError, KeyError) as e:
                    skip(role, "malformed")
                    stats_extra.setdefault("malformed_examples", {}).setdefault(role, f"malformed: {e}")
                    continue
                if n_msgs % 64 == 0:
                    el = time.perf_counter() - t_prog
                    advance(64, mbps=f"{n_bytes / 1e6 / max(el, 1e-9):.1f} MB/s")
            drain(0)
        for w in writers.values():
            w.close()
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        hasher.shutdown(wait=False, cancel_futures=True)
        for w in writers.values():
            w.abort()
        raise
    pool.shutdown()
    if n_msgs == 0 and run.damage:
        p, d = run.damage[0]
        raise IngestError(f"{p}: nothing could be salvaged: {d.what}")

    # the header clock vs log time: the offset maps log-time-only messages (String) into the sync clock
    offsets = {s: w.stamps.log_minus_header_ns() for s, w in writers.items() if w.rows}
    ref = next((offsets[s] for s in ("rgb", "odometry", "tf", "depth", "scan") if offsets.get(s) is not None), None)
    clock_notes = []
    for s, off in offsets.items():
        if off is not None and abs(off) > 60_000_000_000:
            clock_notes.append(
                f"{s}: header stamps run {off / 1e9:+.1f} s from log time (another clock, e.g. sim time); "
                f"sync uses header stamps"
            )
    for s, w in writers.items():
        st = w.stamps
        if st.out_of_order:
            clock_notes.append(f"{s}: {st.out_of_order} header stamps out of order ({st.backward_jumps} jumps back >= 1 s)")
        if st.duplicates:
            clock_notes.append(f"{s}: {st.duplicates} duplicated header stamps")
        if st.count and st.zero_stamps == st.count:
            clock_notes.append(f"{s}: all header stamps are zero; log time (shifted to the header clock) is used")

    # small streams written at the end, in the header clock
    if "instruction" in roles:
        w = TableWriter(tmp, "instructions")
        for log_ns, text in instructions:
            w.add({"log_time_ns": log_ns, "header_stamp_ns": log_ns - (ref or 0), "frame_id": "", "text": text})
        w.close()
        writers["instructions"] = w
    if "ground_truth" in roles:
        w = TableWriter(tmp, "ground_truth")
        for log_ns, st, text in gt_rows:
            w.add({"log_time_ns": log_ns, "header_stamp_ns": st if st >= 0 else log_ns - (ref or 0), "frame_id": "map", "json": text})
        w.close()
        writers["ground_truth"] = w
    if world_text is not None:
        try:
            world = json.loads(world_text)
        except ValueError:
            world = None
            skip("world", "bad_json")
        if world is not None:
            (tmp / WORLD_PATH).parent.mkdir(parents=True, exist_ok=True)
            (tmp / WORLD_PATH).write_text(json.dumps(world, indent=1), encoding="utf-8")

    frames, sync_report = build_frames(tmp, opt.policy, ref)
    pq.write_table(frames, tmp / FRAMES_PATH, compression="zstd")

    # image size for the fallback intrinsics
    cam: dict[str, Any] = {"intrinsics": intrinsics, "source": "camera_info" if intrinsics else "default (no camera_info)"}
    if "rgb" in writers and writers["rgb"].rows:
        first = pq.ParquetFile(tmp / stream_path("rgb")).read_row_group(0, columns=["width", "height"])
        cam["width"], cam["height"] = int(first.column("width")[0].as_py()), int(first.column("height")[0].as_py())
        if intrinsics and (intrinsics["width"], intrinsics["height"]) != (cam["width"], cam["height"]):
            clock_notes.append(
                f"camera_info is {intrinsics['width']}x{intrinsics['height']} but images are {cam['width']}x{cam['height']}"
            )

    damage = [{"file": str(p), "offset": d.offset, "what": d.what, "lost_bytes": d.lost_bytes} for p, d in run.damage]
    sources = []
    for (p, f), h in zip(files, hashes):
        sources.append({"input": str(p), "file": str(f), "size": f.stat().st_size, "sha256": h.result()})
    hasher.shutdown()
    elapsed = time.perf_counter() - t_start
    streams = {}
    for s, w in writers.items():
        st = w.stamps
        dur = (st.max - st.min) if st.count > 1 else 0
        streams[s] = {
            "path": stream_path(s),
            "rows": w.rows,
            "payload_bytes": w.payload_bytes,
            "file_bytes": (tmp / stream_path(s)).stat().st_size,
            "skipped": skipped.get(s, {}) if s not in ("instructions",) else skipped.get("instruction", {}),
            "clock": "header" if s not in ("instructions",) else "log (mapped into the header clock)",
            "rate_hz": (st.count - 1) / (dur / 1e9) if dur > 0 and s != "instructions" else None,
            "stamps": st.to_json(),
        }
    # tf_static shares the tf table; its skips are counted under its role
    if "tf" in streams and skipped.get("tf_static"):
        streams["tf"]["skipped_static"] = skipped["tf_static"]
    log_start = min((w.stamps.min for w in writers.values() if w.stamps.min is not None), default=None)
    log_end = max((w.stamps.max for w in writers.values() if w.stamps.max is not None), default=None)
    info = {
        "format": FORMAT_NAME,
        "format_version": FORMAT_VERSION,
        "created_by": {"tool": "aptk ingest", "aptk_version": _version(), "command": opt.command or sys.argv,
                       "python": sys.version.split()[0]},
        "sources": sources,
        "profile": {"name": profile.name, "source": profile.source,
                    "roles": {r: {"topic": m.topic, "type": m.msgtype, "how": m.how} for r, m in sorted(roles.items())}},
        "topics": {n: {"type": t.msgtype, "count": read_counts.get(n, t.count) if n in by_topic else t.count,
                       "role": by_topic.get(n)} for n, t in sorted(run.topics.items())},
        "messages_read": n_msgs,
        "bytes_read": n_bytes,
        "start_ns": log_start,
        "end_ns": log_end,
        "duration_ns": (log_end - log_start) if log_start is not None else 0,
        "clocks": {
            "sync_clock": "header stamps",
            "per_role": {"rgb": "header", "depth": "header", "odometry": "header", "tf": "header", "scan": "header",
                         "camera_info": "header", "ground_truth": "stamp_ns in the JSON", "instruction": "log time, mapped"},
            "log_minus_header_ns": offsets,
            "log_to_header_shift_ns": ref,
            "notes": clock_notes,
        },
        "sync": {k: v for k, v in sync_report.items() if k != "static_tf"},
        "static_tf": sync_report.get("static_tf", {}),
        "camera": cam,
        "image_codec": opt.image_codec,
        "streams": streams,
        "skipped": skipped,
        "malformed_examples": stats_extra.get("malformed_examples", {}),
        "salvage": {"enabled": opt.salvage, "damage": damage, "lost_bytes": sum(d["lost_bytes"] for d in damage)},
        "world": world_text is not None,
        "ingest_seconds": round(elapsed, 3),
    }
    if opt.mcap:
        from .export import export_mcap

        info["mcap"] = export_mcap(tmp, tmp / MCAP_PATH, info)
    (tmp / INFO_PATH).parent.mkdir(parents=True, exist_ok=True)
    (tmp / INFO_PATH).write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    return IngestSummary(out, int(sync_report.get("frames", 0)), n_msgs, skipped, sync_report.get("dropped", {}),
                         n_bytes, time.perf_counter() - t_start, info["salvage"]["lost_bytes"], info)


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("aptk")
    except Exception:  # noqa: BLE001
        return "unknown"
