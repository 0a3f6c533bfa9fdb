"""A sequential MCAP reader (standalone files and rosbag2 MCAP storage) that knows its byte offset.

Connections come from the summary section when the file has one; a truncated file has none, so
(when salvaging) a first pass over the data collects them. Messages are read record by record, a
chunk at a time, so memory stays at one chunk; a damaged chunk is named by its byte offset.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Iterator

from ..errors import IngestError
from .ros1 import _FIELD_ERRORS, Damage, _Corrupt, _named_errors  # one damage vocabulary for both readers

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
OP_STATISTICS, OP_DATA_END = 0x0B, 0x0F
_REC = struct.Struct("<BQ")


@dataclass
class McapChannel:
    cid: int
    topic: str
    msgtype: str
    schema_encoding: str
    schema: str
    message_encoding: str
    count: int | None = 0


def _str(buf, i: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, i)
    i += 4
    if i + n > len(buf):
        raise ValueError("string runs past its record")
    return bytes(buf[i : i + n]).decode("utf-8", "replace"), i + n


def _parse_schema(buf) -> tuple[int, str, str, bytes]:
    (sid,) = struct.unpack_from("<H", buf, 0)
    name, i = _str(buf, 2)
    enc, i = _str(buf, i)
    (n,) = struct.unpack_from("<I", buf, i)
    return sid, name, enc, bytes(buf[i + 4 : i + 4 + n])


def _parse_channel(buf) -> tuple[int, int, str, str]:
    cid, sid = struct.unpack_from("<HH", buf, 0)
    topic, i = _str(buf, 4)
    enc, i = _str(buf, i)
    return cid, sid, topic, enc


class McapFile:
    def __init__(self, path: Path, *, salvage: bool = False) -> None:
        self.path = Path(path)
        self.salvage = salvage
        self.size = self.path.stat().st_size
        self.damage: list[Damage] = []
        with open(self.path, "rb") as f:
            magic = f.read(8)
        if magic != MAGIC:
            if len(magic) < 8 and MAGIC.startswith(magic):
                raise IngestError(f"{self.path}: truncated at byte {self.size}: not even the MCAP magic is complete")
            raise IngestError(f"{self.path}: not an MCAP file (starts with {magic!r})")
        self._schemas: dict[int, tuple[str, str, bytes]] = {}

    # -- records -------------------------------------------------------------------------------
    def _records(self, f: BinaryIO, start: int) -> Iterator[tuple[int, int, bytes]]:
        """(offset, opcode, content) of each top-level record; raises EOFError at a truncation."""
        pos = start
        while True:
            f.seek(pos)
            head = f.read(9)
            if len(head) < 9:
                raise EOFError(pos)
            op, ln = _REC.unpack(head)
            if pos + 9 + ln > self.size:
                raise EOFError(pos)
            if op == OP_CHUNK or op in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_STATISTICS, OP_FOOTER, OP_DATA_END):
                content = f.read(ln)
            else:
                content = b""  # indexes, attachments, metadata: skipped without reading
            yield pos, op, content
            if op == OP_FOOTER:
                return
            pos += 9 + ln

    def _chunk_records(self, offset: int, content: bytes) -> Iterator[tuple[int, memoryview]]:
        # message_start, message_end, uncompressed_size, uncompressed_crc, compression, records
        try:
            _s, _e, usize, _crc = struct.unpack_from("<QQQI", content, 0)
            comp, i = _str(content, 28)
            (n,) = struct.unpack_from("<Q", content, i)
            data = content[i + 8 : i + 8 + n]
            if len(data) < n:
                raise ValueError("chunk data is shorter than its length field")
            if comp == "zstd":
                import zstandard

                data = zstandard.ZstdDecompressor().decompress(data, max_output_size=usize)
            elif comp == "lz4":
                import lz4.frame

                data = lz4.frame.decompress(data)
            elif comp:
                raise ValueError(f"unknown chunk compression {comp!r}")
            if len(data) != usize:
                raise ValueError(f"chunk decompresses to {len(data)} bytes, its header says {usize}")
            if _crc and zlib.crc32(data) != _crc:  # 0: the writer computed none
                raise ValueError("its records do not match the chunk's CRC (the data is damaged)")
        except Exception as e:  # noqa: BLE001 - decompressors raise their own types
            raise _Corrupt(offset, f"chunk at byte {offset} cannot be decompressed: {e}") from None
        mv = memoryview(data)
        j, m = 0, len(data)
        while j < m:
            if j + 9 > m:
                raise _Corrupt(offset, f"chunk at byte {offset} ends inside a record")
            op, ln = _REC.unpack_from(mv, j)
            if j + 9 + ln > m:
                raise _Corrupt(offset, f"chunk at byte {offset} ends inside a record")
            yield op, mv[j + 9 : j + 9 + ln]
            j += 9 + ln

    def _summary_start(self, f: BinaryIO) -> int | None:
        if self.size < 8 + 8 + 9 + 20:
            return None
        f.seek(self.size - 8)
        if f.read(8) != MAGIC:
            return None
        f.seek(self.size - 8 - 9 - 20)
        head = f.read(9)
        op, ln = _REC.unpack(head)
        if op != OP_FOOTER or ln != 20:
            return None
        summary_start, _summary_offset_start, _crc = struct.unpack("<QQI", f.read(20))
        return summary_start or None

    # -- public -------------------------------------------------------------------------------
    def scan(self) -> dict[int, McapChannel]:
        with _named_errors(self.path, self.salvage):
            return self._scan()

    def _scan(self) -> dict[int, McapChannel]:
        with open(self.path, "rb") as f:
            start = self._summary_start(f)
            if start is not None:
                chans = self._scan_records(self._records(f, start), summary=True)
                if chans:
                    return chans
            if not self.salvage:
                reach = self._reach(f)
                if start is None:
                    raise IngestError(
                        f"{self.path}: truncated or corrupt: no valid footer at the end of the file "
                        f"({self.size} bytes); the records are readable up to byte {reach}; "
                        f"pass --salvage to keep what is readable"
                    )
            return self._scan_data(f)

    def _reach(self, f: BinaryIO) -> int:
        pos = 8
        try:
            for pos, _op, _c in self._records(f, 8):
                pass
            return self.size
        except EOFError as e:
            return e.args[0]

    def _schema_of(self, sid: int) -> tuple[str, str, bytes]:
        return self._schemas.get(sid, ("", "", b""))

    def _channel(self, content) -> McapChannel:
        cid, sid, topic, enc = _parse_channel(content)
        name, senc, data = self._schema_of(sid)
        return McapChannel(cid, topic, name, senc, data.decode("utf-8", "replace"), enc)

    def _scan_records(self, records, *, summary: bool) -> dict[int, McapChannel]:
        chans: dict[int, McapChannel] = {}
        counts: dict[int, int] = {}
        try:
            for _off, op, content in records:
                if op == OP_SCHEMA:
                    sid, name, enc, data = _parse_schema(content)
                    self._schemas[sid] = (name, enc, data)
                elif op == OP_CHANNEL:
                    c = self._channel(content)
                    chans[c.cid] = c
                elif op == OP_STATISTICS:
                    # message_count u64, schema_count u16, channel_count u32, attachment u32,
                    # metadata u32, chunk u32, start u64, end u64, then map<u16, u64>
                    (n,) = struct.unpack_from("<I", content, 42)
                    for k in range(n // 10):
                        cid, cnt = struct.unpack_from("<HQ", content, 46 + 10 * k)
                        counts[cid] = cnt
        except (EOFError, ValueError, struct.error):
            return {}
        for cid, c in chans.items():
            c.count = counts.get(cid, 0) if counts else None  # no statistics record: unknown until read
        return chans

    def _scan_data(self, f: BinaryIO) -> dict[int, McapChannel]:
        chans: dict[int, McapChannel] = {}
        for _ in self._iter(f, None, chans, record_damage=False):
            pass
        return chans

    def messages(self, cids: set[int] | None) -> Iterator[tuple[int, int, memoryview]]:
        with _named_errors(self.path, self.salvage), open(self.path, "rb") as f:
            for cid, t, data in self._iter(f, cids, {}, record_damage=True):
                yield cid, t, data

    def _iter(self, f: BinaryIO, cids: set[int] | None, chans: dict, *, record_damage: bool):
        records = self._records(f, 8)
        pos = 8
        while True:
            try:
                pos, op, content = next(records)
            except StopIteration:
                return
            except EOFError as e:
                at = e.args[0]
                nxt = self._next_chunk(f, at + 1) if self.salvage else None
                if nxt is not None:  # a damaged record length in the middle: go on at the next intact chunk
                    self._damaged(at, f"corrupt record at byte {at} (its length runs past the end of the file); "
                                      f"skipped to the next intact chunk at byte {nxt}", nxt - at, record_damage)
                    records = self._records(f, nxt)
                    continue
                self._damaged(at, f"truncated: the record at byte {at} is incomplete (file ends at byte {self.size})",
                              self.size - at, record_damage)
                return
            if op == OP_DATA_END or op == OP_FOOTER:
                return
            if op == OP_CHUNK:
                try:
                    inner = list(self._chunk_records(pos, content))
                    handled = [x for iop, c in inner for x in self._handle(iop, c, cids, chans)]
                except _Corrupt as e:
                    self._damaged(pos, e.msg, len(content), record_damage)
                    continue
                except _FIELD_ERRORS as e:
                    self._damaged(pos, f"chunk at byte {pos}: a record inside is damaged ({e!r})", len(content), record_damage)
                    continue
                yield from handled
            else:
                try:
                    handled = list(self._handle(op, memoryview(content), cids, chans))
                except _FIELD_ERRORS as e:
                    self._damaged(pos, f"record at byte {pos} is damaged ({e!r})", 9 + len(content), record_damage)
                    continue
                yield from handled

    def _handle(self, op: int, c, cids, chans):
        if op == OP_MESSAGE:
            cid, _seq, log_time, _pub = struct.unpack_from("<HIQQ", c, 0)
            if cid in chans:
                chans[cid].count = (chans[cid].count or 0) + 1
            if cids is None or cid in cids:
                yield cid, log_time, c[22:]
        elif op == OP_SCHEMA:
            sid, name, enc, data = _parse_schema(c)
            self._schemas[sid] = (name, enc, data)
        elif op == OP_CHANNEL:
            ch = self._channel(c)
            chans.setdefault(ch.cid, ch)

    def _next_chunk(self, f: BinaryIO, start: int) -> int | None:
        """Offset of the next chunk record at or after ``start`` that parses, decompresses and (when the
        writer recorded one) matches its CRC; None when there is none."""
        import mmap

        try:
            m = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        except (OSError, ValueError):
            return None
        with m:
            q = m.find(b"\x06", start)
            while q != -1 and q + 9 + 40 <= self.size:
                (ln,) = struct.unpack_from("<Q", m, q + 1)
                if 40 <= ln <= self.size - q - 9:
                    s0, s1, usize, _crc = struct.unpack_from("<QQQI", m, q + 9)
                    (clen,) = struct.unpack_from("<I", m, q + 9 + 28)
                    if s0 <= s1 and clen <= 8 and usize < (1 << 34):
                        try:
                            list(self._chunk_records(q, m[q + 9 : q + 9 + ln]))
                            return q
                        except _Corrupt:
                            pass
                q = m.find(b"\x06", q + 1)
        return None

    def _damaged(self, offset: int, what: str, lost: int, record: bool) -> None:
        if not self.salvage:
            raise IngestError(f"{self.path}: {what}; pass --salvage to keep what is readable")
        if record:
            self.damage.append(Damage(offset, what, max(0, lost)))
