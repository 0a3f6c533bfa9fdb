"""A sequential ROS1 bag (v2.0) reader that knows where it is in the file.

rosbags' reader needs an intact index and reports damage without a position; this one walks the
records from the start (chunks are where the data is anyway), so it can name the byte offset of a
damaged chunk, read unindexed bags, and, when salvaging, skip a bad chunk and go on.
"""

from __future__ import annotations

import bz2
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO, Iterator

from rosbags.typesys.msg import normalize_msgtype

from ..errors import IngestError

MAGIC = b"#ROSBAG V2.0\n"
OP_MSG, OP_BAG_HEADER, OP_INDEX, OP_CHUNK, OP_CONN, OP_CHUNK_INFO = 0x02, 0x03, 0x04, 0x05, 0x07, 0x06
_U32 = struct.Struct("<I")


def _fields(buf: bytes | memoryview) -> dict[str, bytes]:
    out: dict[str, bytes] = {}
    i, n = 0, len(buf)
    while i < n:
        if i + 4 > n:
            raise ValueError("record header field length runs past the header")
        (ln,) = _U32.unpack_from(buf, i)
        i += 4
        if ln > n - i:
            raise ValueError("record header field runs past the header")
        item = bytes(buf[i : i + ln])
        i += ln
        name, sep, value = item.partition(b"=")
        if not sep:
            raise ValueError("record header field without '='")
        out[name.decode("ascii", "replace")] = value
    return out


@dataclass
class Ros1Connection:
    cid: int
    topic: str
    msgtype: str
    msgdef: str
    md5sum: str
    count: int = 0


@dataclass
class Damage:
    """Where reading stopped or what it skipped."""

    offset: int
    what: str
    lost_bytes: int = 0


class Ros1Bag:
    """One ROS1 bag. ``scan()`` finds connections (from the index or, salvaging, from the data);
    ``messages(cids)`` yields ``(cid, log_time_ns, raw_bytes)`` in file order."""

    def __init__(self, path: Path, *, salvage: bool = False) -> None:
        self.path = Path(path)
        self.salvage = salvage
        self.size = self.path.stat().st_size
        self.damage: list[Damage] = []
        with open(self.path, "rb") as f:
            magic = f.read(len(MAGIC))
            if magic != MAGIC:
                if len(magic) < len(MAGIC) and MAGIC.startswith(magic):
                    raise IngestError(f"{self.path}: truncated at byte {self.size}: not even the bag header is complete")
                raise IngestError(f"{self.path}: not a ROS1 bag v2.0 (starts with {magic[:13]!r})")
            self.data_start = f.tell()
            try:
                op, hdr, data_len, _ = self._read_record_header(f, self.data_start)
            except (EOFError, _Corrupt):
                raise IngestError(f"{self.path}: the bag header record at byte {self.data_start} is damaged or "
                                  f"truncated; the file cannot be read") from None
            if op != OP_BAG_HEADER:
                raise IngestError(f"{self.path}: byte {self.data_start}: expected the bag header record, found op {op:#x}")
            self.index_pos = int.from_bytes(hdr.get("index_pos", b"\0" * 8)[:8], "little")
            cc = hdr.get("chunk_count", b"\0\0\0\0")
            self.chunk_count = _U32.unpack(cc)[0] if len(cc) == 4 else 0
            self.records_start = f.tell() + data_len

    # -- low-level record access ---------------------------------------------------------------
    def _read_record_header(self, f: BinaryIO, offset: int):
        """(op, header fields, data length, header length) of the record at ``offset``; raises on damage."""
        raw = f.read(4)
        if len(raw) < 4:
            raise EOFError(offset)
        (hlen,) = _U32.unpack(raw)
        if hlen > self.size - offset:
            raise EOFError(offset)
        hbuf = f.read(hlen)
        if len(hbuf) < hlen:
            raise EOFError(offset)
        try:
            hdr = _fields(hbuf)
        except ValueError as e:
            raise _Corrupt(offset, str(e)) from None
        raw = f.read(4)
        if len(raw) < 4:
            raise EOFError(offset)
        (dlen,) = _U32.unpack(raw)
        op_b = hdr.get("op")
        if not op_b or len(op_b) != 1:
            raise _Corrupt(offset, "record without an op field")
        if offset + 8 + hlen + dlen > self.size:
            raise EOFError(offset)
        return op_b[0], hdr, dlen, hlen

    def _records(self, f: BinaryIO, start: int, stop: int) -> Iterator[tuple[int, int, dict, int]]:
        """Yield (offset, op, header, data_len) with the file positioned at the record's data."""
        pos = start
        while pos < stop:
            f.seek(pos)
            op, hdr, dlen, hlen = self._read_record_header(f, pos)
            yield pos, op, hdr, dlen
            pos = pos + 8 + hlen + dlen

    def _chunk_payload(self, f: BinaryIO, offset: int, hdr: dict, dlen: int) -> bytes | memoryview:
        comp = hdr.get("compression", b"none").decode("ascii", "replace")
        if comp == "none" and dlen >= _MAP_MIN:
            mapped = _map(f, f.tell(), dlen)
            if mapped is not None:
                return mapped
        data = f.read(dlen)
        try:
            if comp == "none":
                return data
            if comp == "lz4":
                import lz4.frame

                return lz4.frame.decompress(data)
            if comp == "bz2":
                return bz2.decompress(data)
        except Exception as e:  # noqa: BLE001 - decompressor errors have no common base
            raise _Corrupt(offset, f"{comp} chunk cannot be decompressed: {e}") from None
        raise _Corrupt(offset, f"chunk with unknown compression {comp!r}")

    @staticmethod
    def _inner(payload: bytes) -> Iterator[tuple[int, dict, memoryview]]:
        mv = memoryview(payload)
        i, n = 0, len(payload)
        while i < n:
            if i + 4 > n:
                raise ValueError("chunk ends inside a record")
            (hlen,) = _U32.unpack_from(mv, i)
            if i + 8 + hlen > n:
                raise ValueError("chunk ends inside a record header")
            hdr = _fields(mv[i + 4 : i + 4 + hlen])
            (dlen,) = _U32.unpack_from(mv, i + 4 + hlen)
            d0 = i + 8 + hlen
            if d0 + dlen > n:
                raise ValueError("chunk ends inside a record's data")
            yield hdr["op"][0], hdr, mv[d0 : d0 + dlen]
            i = d0 + dlen

    @staticmethod
    def _conn(hdr: dict, data: bytes | memoryview) -> Ros1Connection:
        cid = _U32.unpack(hdr["conn"])[0]
        ch = _fields(data)
        topic = hdr.get("topic", ch.get("topic", b"")).decode("utf-8", "replace")
        typ = ch.get("type", b"").decode("utf-8", "replace")
        return Ros1Connection(
            cid,
            topic,
            normalize_msgtype(typ) if typ else "",
            ch.get("message_definition", b"").decode("utf-8", "replace"),
            ch.get("md5sum", b"").decode("ascii", "replace"),
        )

    # -- public ---------------------------------------------------------------------------------
    def scan(self) -> dict[int, Ros1Connection]:
        """Connections with message counts: from the index when intact, else (salvaging) from the data."""
        with _named_errors(self.path, self.salvage):
            return self._scan()

    def _scan(self) -> dict[int, Ros1Connection]:
        with open(self.path, "rb") as f:
            if self.index_pos and self.index_pos <= self.size:
                try:
                    return self._scan_index(f)
                except (EOFError, _Corrupt, *_FIELD_ERRORS):
                    pass
            if not self.salvage:
                where = self._first_damage(f)
                if self.index_pos == 0:
                    raise IngestError(
                        f"{self.path}: the bag is not indexed (index_pos is 0: the recorder did not close it); "
                        f"run `rosbag reindex {self.path.name}`, or pass --salvage to read it sequentially"
                    )
                raise IngestError(
                    f"{self.path}: truncated or corrupt: the index should start at byte {self.index_pos} but "
                    f"the file has {self.size} bytes; the records are readable up to byte {where}; "
                    f"pass --salvage to keep what is readable"
                )
            return self._scan_data(f)

    def _first_damage(self, f: BinaryIO) -> int:
        pos = self.records_start
        try:
            for pos, _op, _hdr, _dlen in self._records(f, self.records_start, self.size):
                pass
            return self.size
        except (EOFError, _Corrupt):
            return pos

    def _scan_index(self, f: BinaryIO) -> dict[int, Ros1Connection]:
        conns: dict[int, Ros1Connection] = {}
        for off, op, hdr, dlen in self._records(f, self.index_pos, self.size):
            if op == OP_CONN:
                c = self._conn(hdr, f.read(dlen))
                conns[c.cid] = c
            elif op == OP_CHUNK_INFO:
                data = f.read(dlen)
                for i in range(0, len(data) - 7, 8):
                    cid, cnt = struct.unpack_from("<II", data, i)
                    if cid in conns:
                        conns[cid].count += cnt
                    else:  # chunk infos may precede a connection in odd writers
                        conns.setdefault(cid, Ros1Connection(cid, "", "", "", "", 0)).count += cnt
        missing = [c for c in conns.values() if not c.topic]
        if missing:
            raise _Corrupt(self.index_pos, "index references unknown connections")
        return conns

    def _scan_data(self, f: BinaryIO) -> dict[int, Ros1Connection]:
        conns: dict[int, Ros1Connection] = {}
        for _cid, _t, _raw, conn in self._iter(f, None, conns_out=conns, record_damage=False):
            pass
        return conns

    def messages(self, cids: set[int] | None) -> Iterator[tuple[int, int, memoryview]]:
        with _named_errors(self.path, self.salvage), open(self.path, "rb") as f:
            for cid, t, raw, _ in self._iter(f, cids, conns_out={}, record_damage=True):
                yield cid, t, raw

    def _iter(self, f: BinaryIO, cids: set[int] | None, *, conns_out: dict, record_damage: bool):
        stop = self.index_pos if (self.index_pos and self.index_pos <= self.size) else self.size
        pos = self.records_start
        while pos < stop:
            f.seek(pos)
            try:
                op, hdr, dlen, hlen = self._read_record_header(f, pos)
            except (EOFError, _Corrupt) as e:
                nxt_chunk = self._next_chunk(f, pos + 1, stop) if self.salvage else None
                if nxt_chunk is not None:  # a damaged header in the middle: the next intact chunk goes on
                    why = e.msg if isinstance(e, _Corrupt) else "its lengths run past the end of the file"
                    self._damaged(pos, f"corrupt record header at byte {pos} ({why}); skipped to the next intact "
                                       f"chunk at byte {nxt_chunk}", nxt_chunk - pos, record_damage)
                    pos = nxt_chunk
                    continue
                if isinstance(e, EOFError) and stop < self.size:
                    self._damaged(pos, f"corrupt record at byte {pos}: its lengths run past the end of the file "
                                       f"({self.size} bytes), though the index starts at byte {stop}", stop - pos, record_damage)
                elif isinstance(e, EOFError):
                    self._damaged(pos, f"truncated: the record at byte {pos} is incomplete (file ends at byte {self.size})",
                                  self.size - pos, record_damage)
                else:
                    self._damaged(pos, f"corrupt record at byte {pos}: {e.msg}", stop - pos, record_damage)
                return
            nxt = pos + 8 + hlen + dlen
            if op == OP_CHUNK:
                try:
                    payload = self._chunk_payload(f, pos, hdr, dlen)
                    records = list(self._inner(payload))
                except _Corrupt as e:
                    self._damaged(pos, f"chunk at byte {pos}: {e.msg}", dlen, record_damage)
                    pos = nxt
                    continue
                except (ValueError, KeyError) as e:
                    self._damaged(pos, f"chunk at byte {pos} is corrupt inside: {e}", dlen, record_damage)
                    pos = nxt
                    continue
                try:
                    parsed = [self._inner_record(iop, ihdr, data) for iop, ihdr, data in records]
                except _FIELD_ERRORS as e:
                    self._damaged(pos, f"chunk at byte {pos}: a record inside has a damaged header ({e!r})", dlen, record_damage)
                    pos = nxt
                    continue
                for kind, item in parsed:
                    if kind == "conn":
                        conns_out.setdefault(item.cid, item)
                    elif kind == "msg":
                        cid, t, data = item
                        if cid in conns_out:
                            conns_out[cid].count += 1
                        if cids is None or cid in cids:
                            yield cid, t, data, None
            elif op in (OP_CONN, OP_MSG):  # connections between chunks; messages of unchunked bags
                try:
                    kind, item = self._inner_record(op, hdr, f.read(dlen))
                except _FIELD_ERRORS as e:
                    self._damaged(pos, f"record at byte {pos} has a damaged header ({e!r})", nxt - pos, record_damage)
                    pos = nxt
                    continue
                if kind == "conn":
                    conns_out.setdefault(item.cid, item)
                else:
                    cid, t, data = item
                    if cid in conns_out:
                        conns_out[cid].count += 1
                    if cids is None or cid in cids:
                        yield cid, t, memoryview(data), None
            pos = nxt

    def _inner_record(self, op: int, hdr: dict, data):
        """("conn", connection) or ("msg", (cid, log time ns, data)) or ("other", None); raises one of
        _FIELD_ERRORS on a damaged header."""
        if op == OP_CONN:
            return "conn", self._conn(hdr, data)
        if op == OP_MSG:
            cid = _U32.unpack(hdr["conn"])[0]
            sec, nsec = struct.unpack("<II", hdr["time"])
            return "msg", (cid, sec * 1_000_000_000 + nsec, data)
        return "other", None

    def _next_chunk(self, f: BinaryIO, start: int, stop: int) -> int | None:
        """Offset of the next chunk record at or after ``start`` whose header parses and whose payload
        decodes, found by its ``op=0x05`` header field; None when there is none."""
        import mmap

        try:
            m = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        except (OSError, ValueError):
            return None
        with m:
            q = m.find(b"\x04\x00\x00\x00op=\x05", start + 4)
            while q != -1 and q < stop:
                # the header starts before the op field: at most a few other fields earlier
                for p in range(max(start, q - 4 - _MAX_HEADER_BEFORE_OP), q - 3):
                    (hlen,) = _U32.unpack_from(m, p)
                    if not (q + 8 - (p + 4) <= hlen <= _MAX_HEADER_BEFORE_OP + 64):
                        continue
                    try:
                        f.seek(p)
                        op, hdr, dlen, _hlen = self._read_record_header(f, p)
                        if op != OP_CHUNK:
                            continue
                        list(self._inner(self._chunk_payload(f, p, hdr, dlen)))
                    except (EOFError, _Corrupt, ValueError, KeyError, struct.error):
                        continue
                    return p
                q = m.find(b"\x04\x00\x00\x00op=\x05", q + 1)
        return None

    def _damaged(self, offset: int, what: str, lost: int, record: bool) -> None:
        if not self.salvage:
            raise IngestError(f"{self.path}: {what}; pass --salvage to keep what is readable")
        if record:
            self.damage.append(Damage(offset, what, max(0, lost)))


_MAX_HEADER_BEFORE_OP = 256  # bytes of other header fields (compression, size) that may precede op
_MAP_MIN = 256 << 10  # uncompressed chunks at least this large are mapped, not read


def _map(f: BinaryIO, pos: int, n: int) -> memoryview | None:
    """A read-only view of ``n`` bytes at ``pos`` mapped from the page cache (no copy, no fresh pages).

    The mapping lives as long as a view of it (a message's data, a row waiting for its row group), so
    resident memory stays at the chunks in flight; None where the file cannot be mapped.
    """
    import mmap

    start = pos - pos % mmap.ALLOCATIONGRANULARITY
    try:
        m = mmap.mmap(f.fileno(), pos - start + n, access=mmap.ACCESS_READ, offset=start)
    except (OSError, ValueError, AttributeError):
        return None
    return memoryview(m)[pos - start :]


_FIELD_ERRORS = (KeyError, IndexError, ValueError, struct.error, UnicodeDecodeError)


class _named_errors:
    """Any damage the record walk did not name itself becomes an IngestError naming the file."""

    def __init__(self, path: Path, salvage: bool = False) -> None:
        self.path, self.salvage = path, salvage

    def __enter__(self):
        return self

    def __exit__(self, typ, e, tb):
        if isinstance(e, (EOFError, _Corrupt, *_FIELD_ERRORS)):
            where = f" at byte {e.offset}" if isinstance(e, _Corrupt) else ""
            hint = "the damage cannot be skipped" if self.salvage else "pass --salvage to keep what is readable"
            raise IngestError(f"{self.path}: the file is damaged{where} ({e!r}); {hint}") from None
        return False


class _Corrupt(Exception):
    def __init__(self, offset: int, msg: str) -> None:
        super().__init__(offset, msg)
        self.offset, self.msg = offset, msg
