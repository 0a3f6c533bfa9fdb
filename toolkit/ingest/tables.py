"""Streaming Parquet table writers with per-stream statistics (stamps, order, clock offset).

Rows are buffered and flushed as a row group when the buffer reaches ``row_group_bytes`` or
``row_group_rows``, so memory stays at about one row group per stream whatever the log length.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..dataset.format import STREAM_SCHEMAS, stream_path

ROW_GROUP_BYTES = 8 << 20
ROW_GROUP_ROWS = 4096
BIG_JUMP_NS = 1_000_000_000  # a backwards step this large is a time jump, not jitter


@dataclass
class StampStats:
    """Order statistics of one stream's header stamps, in arrival order."""

    count: int = 0
    first: int | None = None
    last: int | None = None
    min: int | None = None
    max: int | None = None
    out_of_order: int = 0
    duplicates: int = 0
    backward_jumps: int = 0
    max_backward_ns: int = 0
    zero_stamps: int = 0
    offsets: list[int] = field(default_factory=list)  # log - header, a sample for the clock check
    _prev: int | None = None
    _k_ooo: dict = field(default_factory=dict, repr=False)
    _k_dup: dict = field(default_factory=dict, repr=False)
    _k_jmp: dict = field(default_factory=dict, repr=False)

    def add(self, header_ns: int, log_ns: int) -> None:
        self.count += 1
        if header_ns == 0:
            self.zero_stamps += 1
        if self.first is None:
            self.first = header_ns
        self.min = header_ns if self.min is None else min(self.min, header_ns)
        self.max = header_ns if self.max is None else max(self.max, header_ns)
        p = self._prev
        if p is not None:
            if header_ns == p:
                self.duplicates += 1
            elif header_ns < p:
                self.out_of_order += 1
                back = p - header_ns
                self.max_backward_ns = max(self.max_backward_ns, back)
                if back >= BIG_JUMP_NS:
                    self.backward_jumps += 1
        self._prev = header_ns
        self.last = header_ns
        if len(self.offsets) < 4096 or self.count % 64 == 0:
            self.offsets.append(log_ns - header_ns)

    def merge_counts(self, child: "StampStats", header_ns: int, log_ns: int) -> None:
        """Aggregate of per-key stats: order counters are the sums of the keys'."""
        self.count += 1
        self.zero_stamps += header_ns == 0
        self.first = header_ns if self.first is None else self.first
        self.last = header_ns
        self.min = header_ns if self.min is None else min(self.min, header_ns)
        self.max = header_ns if self.max is None else max(self.max, header_ns)
        self.out_of_order = self.out_of_order - self._k_ooo.get(id(child), 0) + child.out_of_order
        self._k_ooo[id(child)] = child.out_of_order
        self.duplicates = self.duplicates - self._k_dup.get(id(child), 0) + child.duplicates
        self._k_dup[id(child)] = child.duplicates
        self.backward_jumps = self.backward_jumps - self._k_jmp.get(id(child), 0) + child.backward_jumps
        self._k_jmp[id(child)] = child.backward_jumps
        self.max_backward_ns = max(self.max_backward_ns, child.max_backward_ns)
        if len(self.offsets) < 4096 or self.count % 64 == 0:
            self.offsets.append(log_ns - header_ns)

    def log_minus_header_ns(self) -> int | None:
        return int(np.median(self.offsets)) if self.offsets else None

    def to_json(self) -> dict:
        return {
            "first_ns": self.first,
            "last_ns": self.last,
            "min_ns": self.min,
            "max_ns": self.max,
            "out_of_order": self.out_of_order,
            "duplicates": self.duplicates,
            "backward_jumps": self.backward_jumps,
            "max_backward_ns": self.max_backward_ns,
            "zero_stamps": self.zero_stamps,
            "log_minus_header_ns": self.log_minus_header_ns(),
        }


def _blob_chunks(values: list) -> pa.ChunkedArray:
    """A binary column as one chunk per value, each wrapping the value's own buffer: no copy.

    The image bytes (a view of the read chunk for raw, cv2's output array for PNG/JPEG) go straight
    to the Parquet page writer; concatenating them first cost a full memcpy under the GIL.
    """
    chunks = []
    for v in values:
        buf = pa.py_buffer(v)
        off = pa.py_buffer(np.array([0, buf.size], np.int32))
        chunks.append(pa.Array.from_buffers(pa.binary(), 1, [None, off, buf]))
    return pa.chunked_array(chunks, pa.binary())


def _to_arrow(values: list, typ: pa.DataType) -> pa.Array | pa.ChunkedArray:
    """Blob columns without a copy; float-list columns from one concatenated buffer (no per-value Python work)."""
    if typ == pa.binary():
        return _blob_chunks(values)
    if pa.types.is_list(typ) and typ.value_type == pa.float32():
        parts = [np.asarray(v, np.float32) for v in values]
        lengths = np.fromiter((len(p) for p in parts), np.int64, len(parts))
        offsets = np.zeros(len(parts) + 1, np.int64)
        np.cumsum(lengths, out=offsets[1:])
        if offsets[-1] < 2**31:
            data = np.concatenate(parts) if parts else np.zeros(0, np.float32)
            off = pa.py_buffer(offsets.astype(np.int32))
            return pa.ListArray.from_arrays(pa.Array.from_buffers(pa.int32(), len(parts) + 1, [None, off]),
                                            pa.array(data, pa.float32()))
    return pa.array(values, type=typ)


class TableWriter:
    """Writes one stream's Parquet file in row groups; zstd everywhere, no dictionary for blobs."""

    def __init__(self, root: Path, stream: str, *, compression_level: int = 1, encoded_blobs: bool = False,
                 row_group_bytes: int = ROW_GROUP_BYTES, row_group_rows: int = ROW_GROUP_ROWS) -> None:
        """``encoded_blobs``: the ``data`` column holds PNG/JPEG, which zstd cannot shrink: stored as is."""
        self.stream = stream
        self.schema: pa.Schema = STREAM_SCHEMAS[stream]
        self.path = root / stream_path(stream)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        blobs = {"data", "ranges", "intensities"}
        self._writer = pq.ParquetWriter(
            self.path,
            self.schema,
            compression={f.name: ("NONE" if encoded_blobs and f.name == "data" else "ZSTD") for f in self.schema},
            compression_level={f.name: compression_level for f in self.schema if not (encoded_blobs and f.name == "data")},
            use_dictionary=[f.name for f in self.schema if f.name not in blobs and f.name != "log_time_ns" and f.name != "header_stamp_ns"],
            write_statistics=["log_time_ns", "header_stamp_ns"],
        )
        self._rg_bytes, self._rg_rows = row_group_bytes, row_group_rows
        self._exec: ThreadPoolExecutor | None = None
        self._inflight = None
        self._cols: dict[str, list] = {f.name: [] for f in self.schema}
        self._buffered_bytes = 0
        self.rows = 0
        self.payload_bytes = 0
        self.stamps = StampStats()
        # TF carries many transforms per stamp: order is judged per child frame (static ones not at all)
        self._per_child: dict[str, StampStats] | None = {} if stream == "tf" else None
        self.skipped: dict[str, int] = {}

    def add(self, row: dict, nbytes: int = 64) -> int:
        """Append a row; returns its row index in the table."""
        for k, col in self._cols.items():
            col.append(row[k])
        if self._per_child is None:
            self.stamps.add(row["header_stamp_ns"], row["log_time_ns"])
        elif not row["is_static"]:
            st = self._per_child.setdefault(row["child_frame_id"], StampStats())
            st.add(row["header_stamp_ns"], row["log_time_ns"])
            self.stamps.merge_counts(st, row["header_stamp_ns"], row["log_time_ns"])
        self._buffered_bytes += nbytes
        self.payload_bytes += nbytes
        idx = self.rows
        self.rows += 1
        if self._buffered_bytes >= self._rg_bytes or len(self._cols["log_time_ns"]) >= self._rg_rows:
            self.flush()
        return idx

    def skip(self, reason: str) -> None:
        self.skipped[reason] = self.skipped.get(reason, 0) + 1

    def flush(self) -> None:
        """Hand the buffered rows to the background writer (compression runs there, GIL released)."""
        if not self._cols["log_time_ns"]:
            return
        arrays = [_to_arrow(self._cols[f.name], f.type) for f in self.schema]
        arrays = [a if isinstance(a, pa.ChunkedArray) else pa.chunked_array([a], a.type) for a in arrays]
        table = pa.Table.from_arrays(arrays, schema=self.schema)
        for col in self._cols.values():
            col.clear()
        self._buffered_bytes = 0
        self._wait()  # at most one row group in flight per stream: memory stays bounded
        if self._exec is None:
            self._exec = ThreadPoolExecutor(max_workers=1, thread_name_prefix=f"aptk-write-{self.stream}")
        self._inflight = self._exec.submit(self._writer.write_table, table)

    def _wait(self) -> None:
        if self._inflight is not None:
            fut, self._inflight = self._inflight, None
            fut.result()

    def close(self) -> None:
        self.flush()
        self._wait()
        if self._exec is not None:
            self._exec.shutdown()
        self._writer.close()

    def abort(self) -> None:
        try:
            if self._exec is not None:
                self._exec.shutdown(wait=True, cancel_futures=True)
            self._writer.close()
        except Exception:  # noqa: BLE001 - the whole temporary dataset is removed anyway
            pass
