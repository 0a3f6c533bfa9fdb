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
from ..atomic import check_output_path, recover, replace_dir
from ..errors import IngestError, OutputError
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
    allow_empty: bool = False  # write a dataset without frames (no camera, or every frame dropped)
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
def check_output(out: Path, inputs: list[Path], force: bool) -> None:
    out_abs = out.resolve()
    for p in inputs:
        pa_ = Path(p).resolve()
        if pa_ == out_abs or out_abs in pa_.parents:
            raise IngestError(f"--out {out} would overwrite the input {p}; choose another output directory")
        if pa_ in out_abs.parents:
            raise IngestError(f"--out {out} lies inside the input {p}; choose a directory outside it")
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise IngestError(f"--out {out} exists and is not a directory; remove it or choose another path")
        if not force:
            raise IngestError(f"{out} already exists; pass --force to replace it (the old one is kept until the new one is complete)")
        if any(out.iterdir()) and not (out / INFO_PATH).is_file():
            raise IngestError(f"{out} exists and is not an aptk dataset; --force only replaces datasets, remove it yourself")
    check_output_path(out, what="--out", is_dir=True)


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
    if opt.workers < 0:
        raise IngestError(f"--workers {opt.workers}: give a positive number of encoder threads (0: one per core)")
    paths = [Path(p) for p in paths]
    out = Path(out)
    recover(out)  # a killed earlier ingest: its old dataset back in place, its temporaries gone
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
    tmp = out.with_name(f".{out.name}.partial-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        tmp.mkdir()
    except OSError as e:
        raise OutputError(f"--out {out}: cannot create a folder in {out.parent}: {e.strerror}") from None
    old_handler = None
    if hasattr(signal, "SIGTERM") and _main_thread():
        old_handler = signal.signal(signal.SIGTERM, _on_term)
    try:
        summary = _ingest_into(tmp, run, roles, by_topic, profile, opt, paths)
        if summary.frames == 0 and not opt.allow_empty:
            raise IngestError(f"{', '.join(map(str, paths))}: no frames: {_why_no_frames(summary.info)}; "
                              f"nothing was written (pass --allow-empty to keep a dataset without frames)")
        replace_dir(tmp, out)
        summary.out = out
        return summary
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        if old_handler is not None:
            signal.signal(signal.SIGTERM, old_handler)


def _why_no_frames(info: dict) -> str:
    sync = info.get("sync", {})
    if not sync.get("rgb_messages"):
        rgb = info["profile"]["roles"].get("rgb")
        skipped = info["skipped"].get("rgb")
        if skipped:
            return f"every camera message of {rgb['topic']} was skipped ({', '.join(f'{k} {v}' for k, v in skipped.items())})"
        return f"the camera topic {rgb['topic']} has no messages" if rgb else "no topic has the rgb role (the log has no camera topic)"
    dropped = ", ".join(f"{k} {v}" for k, v in sync.get("dropped", {}).items())
    return f"all {sync['rgb_messages']} RGB messages were dropped ({dropped})"


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


# -- the streaming pass: one handler per role --------------------------------------------------------
class _Pass:
    """State of the streaming pass: the stream writers, the encoder pool and what the small roles collect."""

    def __init__(self, tmp: Path, roles, opt: IngestOptions) -> None:
        self.opt = opt
        self.workers = opt.workers or os.cpu_count() or 2
        self.writers: dict[str, TableWriter] = {}
        for role, stream in ROLE_STREAM.items():
            if role in roles and stream not in self.writers:
                self.writers[stream] = TableWriter(tmp, stream, compression_level=opt.compression_level,
                                                   encoded_blobs=stream in ("rgb", "depth") and opt.image_codec != "raw")
        self.skipped: dict[str, dict[str, int]] = {}
        self.malformed: dict[str, str] = {}
        self.instructions: list[tuple[int, str]] = []
        self.gt_rows: list[tuple[int, int, str]] = []
        self.world_text: str | None = None
        self.intrinsics: dict | None = None
        self.pool = cf.ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="aptk-encode")
        self.pending: deque = deque()
        self.max_pending = 3 * self.workers

    def skip(self, role: str, reason: str) -> None:
        d = self.skipped.setdefault(role, {})
        d[reason] = d.get(reason, 0) + 1

    def drain(self, limit: int) -> None:
        while len(self.pending) > limit:
            writer, base, fut, role = self.pending.popleft()
            try:
                fmt, data, step, scale = fut.result()
            except Exception:  # noqa: BLE001 - a frame cv2 cannot encode is skipped and counted
                self.skip(role, "encode_error")
                continue
            base.update(format=fmt, data=data, step=step, depth_scale=scale)
            writer.add(base, len(data))


def _header_fields(msg, log_ns: int) -> dict:
    return {"log_time_ns": log_ns, "header_stamp_ns": convert.stamp_ns(msg.header), "frame_id": convert.frame_id(msg.header)}


def _on_image(st: _Pass, role: str, conn, log_ns: int, raw, msg) -> None:
    w = st.writers[role]
    base = _header_fields(msg, log_ns)
    if conn.msgtype.endswith("CompressedImage"):
        row = convert.compressed_row(msg, role)
        row.update(base)
        fut: cf.Future = cf.Future()
        fut.set_result((row["format"], row["data"], 0, row["depth_scale"]))
        base.update(width=row["width"], height=row["height"], encoding=row["encoding"])
    else:
        job = convert.image_job(msg, role)
        owner = raw.obj if isinstance(raw, memoryview) else raw
        if st.opt.image_codec == "raw" and len(owner) <= 4 * len(raw):
            job["copy"] = False  # pins at most a small read chunk until its row group is written
        base.update(width=job["width"], height=job["height"], encoding=job["encoding"])
        if st.opt.image_codec == "raw":  # nothing to encode: no round trip through the pool
            fut = cf.Future()
            fut.set_result(convert.encode_image(job, role, "raw"))
        else:
            fut = st.pool.submit(convert.encode_image, job, role, st.opt.image_codec)
    st.pending.append((w, base, fut, role))
    st.drain(st.max_pending)


def _on_odometry(st: _Pass, role: str, conn, log_ns: int, raw, msg) -> None:
    row = convert.odometry_row(msg)
    row.update(_header_fields(msg, log_ns))
    st.writers["odometry"].add(row)


def _on_tf(st: _Pass, role: str, conn, log_ns: int, raw, msg) -> None:
    for row in convert.tf_rows(msg, role == "tf_static"):
        row["log_time_ns"] = log_ns
        st.writers["tf"].add(row)


def _on_scan(st: _Pass, role: str, conn, log_ns: int, raw, msg) -> None:
    row = convert.scan_row(msg)
    row.update(_header_fields(msg, log_ns))
    st.writers["scan"].add(row, 8 * len(row["ranges"]))


def _on_camera_info(st: _Pass, role: str, conn, log_ns: int, raw, msg) -> None:
    row = convert.camera_info_row(msg)
    row.update(_header_fields(msg, log_ns))
    st.writers["camera_info"].add(row)
    if st.intrinsics is None and row["k"][0] > 0:
        k = row["k"]
        st.intrinsics = {"width": row["width"], "height": row["height"], "fx": k[0], "fy": k[4], "cx": k[2], "cy": k[5],
                         "distortion_model": row["distortion_model"], "d": row["d"], "frame_id": row["frame_id"]}


def _on_instruction(st: _Pass, role: str, conn, log_ns: int, raw, msg) -> None:
    st.instructions.append((log_ns, str(msg.data)))


def _on_ground_truth(st: _Pass, role: str, conn, log_ns: int, raw, msg) -> None:
    text = str(msg.data)
    stamp = convert.ground_truth_stamp(text)
    st.gt_rows.append((log_ns, stamp if stamp is not None else -1, text))


def _on_world(st: _Pass, role: str, conn, log_ns: int, raw, msg) -> None:
    st.world_text = str(msg.data)


HANDLERS = {
    "rgb": _on_image, "depth": _on_image, "odometry": _on_odometry, "tf": _on_tf, "tf_static": _on_tf, "scan": _on_scan,
    "camera_info": _on_camera_info, "instruction": _on_instruction, "ground_truth": _on_ground_truth, "world": _on_world,
}


def _stream(st: _Pass, run: Run, by_topic: dict[str, str]) -> tuple[int, int, dict[str, int]]:
    """The one pass over the log; returns (messages, bytes, messages read per topic)."""
    n_msgs = n_bytes = 0
    read_counts: dict[str, int] = {}
    wanted = sum(run.topics[t].count or 0 for t in by_topic)
    with progress_bar("ingest", total=wanted or None, quiet=st.opt.quiet, unit="msg") as advance:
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
                st.skip(role, "deserialize_error")
                continue
            try:
                HANDLERS[role](st, role, conn, log_ns, raw, msg)
            except convert.Malformed as e:
                st.skip(role, e.reason)
                st.malformed.setdefault(role, f"{e.reason}: {e.detail}")
            except (AttributeError, TypeError, ValueError, KeyError) as e:
                st.skip(role, "malformed")
                st.malformed.setdefault(role, f"malformed: {e}")
            if n_msgs % 64 == 0:
                el = time.perf_counter() - t_prog
                advance(64, mbps=f"{n_bytes / 1e6 / max(el, 1e-9):.1f} MB/s")
        st.drain(0)
    return n_msgs, n_bytes, read_counts


# -- after the pass ---------------------------------------------------------------------------------
def _clock_notes(writers: dict[str, TableWriter]) -> tuple[dict, int | None, list[str]]:
    """Per-stream log-minus-header offsets, the shift that maps log time into the header clock, notes."""
    offsets = {s: w.stamps.log_minus_header_ns() for s, w in writers.items() if w.rows}
    ref = next((offsets[s] for s in ("rgb", "odometry", "tf", "depth", "scan") if offsets.get(s) is not None), None)
    notes = []
    for s, off in offsets.items():
        if off is not None and abs(off) > 60_000_000_000:
            notes.append(f"{s}: header stamps run {off / 1e9:+.1f} s from log time (another clock, e.g. sim time); "
                         f"sync uses header stamps")
    for s, w in writers.items():
        stt = w.stamps
        if stt.out_of_order:
            notes.append(f"{s}: {stt.out_of_order} header stamps out of order ({stt.backward_jumps} jumps back >= 1 s)")
        if stt.duplicates:
            notes.append(f"{s}: {stt.duplicates} duplicated header stamps")
        if stt.count and stt.zero_stamps == stt.count:
            notes.append(f"{s}: all header stamps are zero; log time (shifted to the header clock) is used")
    return offsets, ref, notes


def _write_small_streams(tmp: Path, st: _Pass, roles, ref: int | None) -> None:
    """Instructions and ground truth, written at the end in the header clock; the world JSON."""
    if "instruction" in roles:
        w = TableWriter(tmp, "instructions")
        for log_ns, text in st.instructions:
            w.add({"log_time_ns": log_ns, "header_stamp_ns": log_ns - (ref or 0), "frame_id": "", "text": text})
        w.close()
        st.writers["instructions"] = w
    if "ground_truth" in roles:
        w = TableWriter(tmp, "ground_truth")
        for log_ns, stamp, text in st.gt_rows:
            w.add({"log_time_ns": log_ns, "header_stamp_ns": stamp if stamp >= 0 else log_ns - (ref or 0), "frame_id": "map", "json": text})
        w.close()
        st.writers["ground_truth"] = w
    if st.world_text is not None:
        try:
            world = json.loads(st.world_text)
        except ValueError:
            world = None
            st.skip("world", "bad_json")
        if world is not None:
            (tmp / WORLD_PATH).parent.mkdir(parents=True, exist_ok=True)
            (tmp / WORLD_PATH).write_text(json.dumps(world, indent=1), encoding="utf-8")


def _camera(tmp: Path, st: _Pass, notes: list[str]) -> dict[str, Any]:
    """Intrinsics (from camera_info) and the image size for the fallback intrinsics."""
    cam: dict[str, Any] = {"intrinsics": st.intrinsics, "source": "camera_info" if st.intrinsics else "default (no camera_info)"}
    if "rgb" in st.writers and st.writers["rgb"].rows:
        first = pq.ParquetFile(tmp / stream_path("rgb")).read_row_group(0, columns=["width", "height"])
        cam["width"], cam["height"] = int(first.column("width")[0].as_py()), int(first.column("height")[0].as_py())
        intr = st.intrinsics
        if intr and (intr["width"], intr["height"]) != (cam["width"], cam["height"]):
            notes.append(f"camera_info is {intr['width']}x{intr['height']} but images are {cam['width']}x{cam['height']}")
    return cam


def _streams_info(tmp: Path, st: _Pass) -> dict:
    streams = {}
    for s, w in st.writers.items():
        stt = w.stamps
        dur = (stt.max - stt.min) if stt.count > 1 else 0
        streams[s] = {
            "path": stream_path(s),
            "rows": w.rows,
            "payload_bytes": w.payload_bytes,
            "file_bytes": (tmp / stream_path(s)).stat().st_size,
            "skipped": st.skipped.get(s, {}) if s not in ("instructions",) else st.skipped.get("instruction", {}),
            "clock": "header" if s not in ("instructions",) else "log (mapped into the header clock)",
            "rate_hz": (stt.count - 1) / (dur / 1e9) if dur > 0 and s != "instructions" else None,
            "stamps": stt.to_json(),
        }
    # tf_static shares the tf table; its skips are counted under its role
    if "tf" in streams and st.skipped.get("tf_static"):
        streams["tf"]["skipped_static"] = st.skipped["tf_static"]
    return streams


def _ingest_into(tmp: Path, run: Run, roles, by_topic, profile, opt: IngestOptions, paths) -> IngestSummary:
    t_start = time.perf_counter()
    st = _Pass(tmp, roles, opt)
    hasher = cf.ThreadPoolExecutor(max_workers=1, thread_name_prefix="aptk-sha256")
    files = [(p, f) for p in paths for f in _source_files(p)]
    hashes = [hasher.submit(_sha256, f) for _p, f in files]
    try:
        n_msgs, n_bytes, read_counts = _stream(st, run, by_topic)
        for w in st.writers.values():
            w.close()
    except BaseException:
        st.pool.shutdown(wait=False, cancel_futures=True)
        hasher.shutdown(wait=False, cancel_futures=True)
        for w in st.writers.values():
            w.abort()
        raise
    st.pool.shutdown()
    if n_msgs == 0 and run.damage:
        p, d = run.damage[0]
        raise IngestError(f"{p}: nothing could be salvaged: {d.what}")

    offsets, ref, clock_notes = _clock_notes(st.writers)
    _write_small_streams(tmp, st, roles, ref)
    frames, sync_report = build_frames(tmp, opt.policy, ref)
    pq.write_table(frames, tmp / FRAMES_PATH, compression="zstd")
    cam = _camera(tmp, st, clock_notes)

    damage = [{"file": str(p), "offset": d.offset, "what": d.what, "lost_bytes": d.lost_bytes} for p, d in run.damage]
    sources = [{"input": str(p), "file": str(f), "size": f.stat().st_size, "sha256": h.result()}
               for (p, f), h in zip(files, hashes)]
    hasher.shutdown()
    elapsed = time.perf_counter() - t_start
    streams = _streams_info(tmp, st)
    log_start = min((w.stamps.min for w in st.writers.values() if w.stamps.min is not None), default=None)
    log_end = max((w.stamps.max for w in st.writers.values() if w.stamps.max is not None), default=None)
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
        "skipped": st.skipped,
        "malformed_examples": st.malformed,
        "salvage": {"enabled": opt.salvage, "damage": damage, "lost_bytes": sum(d["lost_bytes"] for d in damage)},
        "world": st.world_text is not None,
        "ingest_seconds": round(elapsed, 3),
    }
    if opt.mcap:
        from .export import export_mcap

        info["mcap"] = export_mcap(tmp, tmp / MCAP_PATH, info)
    (tmp / INFO_PATH).parent.mkdir(parents=True, exist_ok=True)
    (tmp / INFO_PATH).write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    return IngestSummary(Path(), int(sync_report.get("frames", 0)), n_msgs, st.skipped, sync_report.get("dropped", {}),
                         n_bytes, time.perf_counter() - t_start, info["salvage"]["lost_bytes"], info)


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("aptk")
    except Exception:  # noqa: BLE001
        return "unknown"
