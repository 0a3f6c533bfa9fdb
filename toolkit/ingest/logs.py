"""Open one run's log files (ROS1 bags, ROS 2 bag folders, standalone MCAP) as one time-ordered stream.

``open_run(paths)`` returns a ``Run``: its topics (name, type, count, files), and ``messages(topics)``
yielding ``(topic, log_time_ns, msg)`` merged across files in log-time order (split bags), with the
message deserialized with the file's own type definitions, or a ROS typestore where the file has none.
"""

from __future__ import annotations

import heapq
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.msg import normalize_msgtype

from ..errors import IngestError
from ..yamlpos import safe_load
from .mcapfile import McapFile
from .ros1 import Damage, Ros1Bag

_DEFAULTS: dict[str, Any] = {}


def default_typestore(ros: int):
    key = f"ros{ros}"
    if key not in _DEFAULTS:
        _DEFAULTS[key] = get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)
    return _DEFAULTS[key]


@dataclass
class Conn:
    """One connection (channel) of one file."""

    file: "LogFile"
    cid: int
    topic: str
    msgtype: str
    count: int | None  # None: the file does not say (an MCAP without statistics)
    encoding: str  # "ros1" or "cdr" (or another MCAP message encoding)
    msgdef: str = ""  # the file's own definition text, if any
    msgdef_format: str = ""  # "msg", "idl" or ""
    _deser: Callable | None = field(default=None, repr=False)

    def deserializer(self) -> Callable[[Any], Any]:
        """Resolve this connection's type; raises IngestError naming the type if nothing defines it."""
        if self._deser is None:
            self._deser = self.file.resolve(self)
        return self._deser


@dataclass
class Topic:
    name: str
    msgtype: str
    count: int | None
    conns: list[Conn]


class LogFile:
    """Base: a file with connections and a message iterator."""

    path: Path
    kind: str
    damage: list[Damage]

    def __init__(self) -> None:
        self._store = None
        self._registered: set[str] = set()

    def connections(self) -> list[Conn]:
        raise NotImplementedError

    def raw_messages(self, cids: set[int]) -> Iterator[tuple[int, int, Any]]:
        raise NotImplementedError

    def resolve(self, conn: Conn) -> Callable[[Any], Any]:
        ros = 1 if conn.encoding == "ros1" else 2
        if conn.encoding not in ("ros1", "cdr"):
            raise IngestError(
                f"{self.path}: topic {conn.topic} ({conn.msgtype or 'no type'}) uses message encoding "
                f"{conn.encoding!r}; only ROS 1 and ROS 2 (CDR) messages can be read"
            )
        if self._store is None:
            self._store = get_typestore(Stores.EMPTY)
        store = self._store
        if conn.msgtype not in self._registered:
            types: dict = {}
            if conn.msgdef:
                try:
                    if conn.msgdef_format == "idl":
                        sep = "=" * 80 + "\n"
                        parts = conn.msgdef.split(sep)[1:] if conn.msgdef.startswith(f"{sep}IDL: ") else [None]
                        if parts == [None]:
                            types.update(get_types_from_idl(conn.msgdef))
                        else:
                            for p in parts:
                                types.update(get_types_from_idl(p.split("\n", 1)[1]))
                    else:
                        types.update(get_types_from_msg(conn.msgdef, conn.msgtype))
                except Exception as e:  # noqa: BLE001 - typesys raises several types
                    raise IngestError(
                        f"{self.path}: topic {conn.topic}: the file's definition of {conn.msgtype} cannot be parsed: {e}"
                    ) from None
            else:
                fallback = default_typestore(ros)
                if conn.msgtype not in fallback.fielddefs:
                    raise IngestError(
                        f"{self.path}: topic {conn.topic} has type {conn.msgtype}, which the file does not define "
                        f"and the ROS {ros} typestore does not know; ingest without that topic "
                        f"(it is needed for a role: pass --topic ROLE= to leave the role out)"
                    )
                types = dict(fallback.fielddefs)
            try:
                store.register({k: v for k, v in types.items() if k not in store.fielddefs})
            except Exception as e:  # noqa: BLE001
                raise IngestError(f"{self.path}: topic {conn.topic}: cannot register {conn.msgtype}: {e}") from None
            self._registered.add(conn.msgtype)
        typ = conn.msgtype
        if ros == 1:
            return lambda raw: store.deserialize_ros1(raw, typ)
        return lambda raw: store.deserialize_cdr(raw, typ)


class Ros1File(LogFile):
    kind = "ros1"

    def __init__(self, path: Path, salvage: bool) -> None:
        super().__init__()
        self.path = path
        self.bag = Ros1Bag(path, salvage=salvage)
        self.damage = self.bag.damage
        self._conns = [
            Conn(self, c.cid, c.topic, c.msgtype, c.count, "ros1", c.msgdef, "msg" if c.msgdef else "")
            for c in self.bag.scan().values()
        ]

    def connections(self) -> list[Conn]:
        return self._conns

    def raw_messages(self, cids):
        return self.bag.messages(cids)


class McapLogFile(LogFile):
    kind = "mcap"

    def __init__(self, path: Path, salvage: bool) -> None:
        super().__init__()
        self.path = path
        self.mcap = McapFile(path, salvage=salvage)
        self.damage = self.mcap.damage
        self._conns = []
        for c in self.mcap.scan().values():
            fmt = {"ros2msg": "msg", "ros1msg": "msg", "ros2idl": "idl"}.get(c.schema_encoding, "")
            typ = c.msgtype
            if typ.count("/") == 1:  # ROS 1 schema names (sensor_msgs/Image) in the rosbags spelling
                typ = normalize_msgtype(typ)
            self._conns.append(Conn(self, c.cid, c.topic, typ, c.count, c.message_encoding, c.schema if fmt else "", fmt))
            if c.schema_encoding and not fmt:
                self._conns[-1].msgdef_format = c.schema_encoding  # e.g. jsonschema, protobuf: unreadable

    def connections(self) -> list[Conn]:
        return self._conns

    def raw_messages(self, cids):
        return self.mcap.messages(cids)


class Sqlite3File(LogFile):
    """A rosbag2 sqlite3 database, read directly with sqlite3 (a cursor in timestamp order)."""

    kind = "sqlite3"

    def __init__(self, path: Path, salvage: bool) -> None:
        super().__init__()
        self.path = path
        self.salvage = salvage
        self.damage = []
        try:
            self._db = sqlite3.connect(f"file:{path}?mode=ro", uri=True, check_same_thread=False)
            tables = {r[0] for r in self._db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
            if not {"topics", "messages"} <= tables:
                raise IngestError(f"{path}: not a rosbag2 database (tables {sorted(tables)})")
            defs: dict[str, tuple[str, str]] = {}
            if "message_definitions" in tables:
                for typ, enc, text in self._db.execute(
                    "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions"
                ):
                    defs[typ] = ({"ros2msg": "msg", "ros2idl": "idl"}.get(enc, ""), text or "")
            counts = dict(self._db.execute("SELECT topic_id, count(*) FROM messages GROUP BY topic_id").fetchall())
            self._conns = []
            for tid, name, typ, ser in self._db.execute("SELECT id, name, type, serialization_format FROM topics"):
                fmt, text = defs.get(typ, ("", ""))
                self._conns.append(Conn(self, tid, name, typ, counts.get(tid, 0), ser or "cdr", text if fmt else "", fmt))
        except sqlite3.DatabaseError as e:
            raise IngestError(f"{path}: the sqlite3 database cannot be read: {e}") from None

    def connections(self) -> list[Conn]:
        return self._conns

    def raw_messages(self, cids):
        ids = sorted(cids)
        q = f"SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({','.join('?' * len(ids))}) ORDER BY timestamp"
        try:
            for tid, t, data in self._db.execute(q, ids):
                yield tid, t, data
        except sqlite3.DatabaseError as e:
            if not self.salvage:
                raise IngestError(f"{self.path}: the sqlite3 database is damaged: {e}; pass --salvage to keep what is readable") from None
            self.damage.append(Damage(-1, f"sqlite3 database damaged: {e}", 0))


def _bag2_files(folder: Path, salvage: bool) -> list[LogFile]:
    meta_path = folder / "metadata.yaml"
    try:
        meta = safe_load(meta_path.read_text(encoding="utf-8")) or {}
        info = meta["rosbag2_bagfile_information"]
        storage = info.get("storage_identifier", "")
        rels = info.get("relative_file_paths") or []
    except (OSError, KeyError, TypeError, Exception) as e:  # noqa: BLE001
        raise IngestError(f"{meta_path}: not a valid rosbag2 metadata.yaml: {e}") from None
    if storage == "sqlite3":
        files = [folder / r for r in rels] or sorted(folder.glob("*.db3"))
        if not files or not all(p.exists() for p in files):
            raise IngestError(f"{folder}: metadata.yaml lists {rels} but the database files are missing")
        return [Sqlite3File(p, salvage) for p in files]
    if storage == "mcap":
        files = [folder / r for r in rels] or sorted(folder.glob("*.mcap"))
        missing = [str(p) for p in files if not p.exists()]
        if missing or not files:
            raise IngestError(f"{folder}: metadata.yaml lists files that are missing: {missing or rels}")
        out = [McapLogFile(p, salvage) for p in files]
        counts = {}
        for tw in info.get("topics_with_message_count") or []:
            try:
                counts[tw["topic_metadata"]["name"]] = int(tw["message_count"])
            except (KeyError, TypeError, ValueError):
                continue
        if len(out) == 1:
            for c in out[0].connections():
                if c.count is None and c.topic in counts:
                    c.count = counts[c.topic]
        return out
    raise IngestError(f"{folder}: unsupported rosbag2 storage {storage!r} (sqlite3 and mcap are supported)")


def open_file(path: Path, *, salvage: bool = False) -> list[LogFile]:
    path = Path(path)
    if not path.exists():
        raise IngestError(f"{path}: no such file or folder")
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return _bag2_files(path, salvage)
        raise IngestError(f"{path}: a folder without metadata.yaml is not a ROS 2 bag")
    with open(path, "rb") as f:
        head = f.read(16)
    if not head:
        raise IngestError(f"{path}: the file is empty (0 bytes)")
    if head.startswith(b"#ROSBAG"):
        return [Ros1File(path, salvage)]
    if head.startswith(b"\x89MCAP"):
        return [McapLogFile(path, salvage)]
    if head.startswith(b"SQLite format 3"):
        folder = path.parent
        if (folder / "metadata.yaml").is_file():
            return _bag2_files(folder, salvage)
        raise IngestError(f"{path}: a .db3 without its metadata.yaml; pass the bag folder {folder}")
    raise IngestError(f"{path}: not a ROS1 bag, ROS 2 bag or MCAP file (starts with {head[:8]!r})")


def _tagged(f: LogFile, i: int, conns: dict[int, Conn]):
    for cid, t, raw in f.raw_messages(set(conns)):
        yield t, i, conns[cid], raw


class Run:
    """All files of one run; topics aggregated across files (split bags)."""

    def __init__(self, paths: list[Path], *, salvage: bool = False) -> None:
        if not paths:
            raise IngestError("no input logs given")
        self.paths = [Path(p) for p in paths]
        self.files: list[LogFile] = []
        for p in self.paths:
            self.files.extend(open_file(p, salvage=salvage))
        self.topics: dict[str, Topic] = {}
        for f in self.files:
            for c in f.connections():
                t = self.topics.get(c.topic)
                if t is None:
                    self.topics[c.topic] = Topic(c.topic, c.msgtype, c.count, [c])
                else:
                    if t.msgtype != c.msgtype:
                        raise IngestError(
                            f"topic {c.topic} has type {t.msgtype} in {t.conns[0].file.path} "
                            f"but {c.msgtype} in {f.path}"
                        )
                    t.count = None if (t.count is None or c.count is None) else t.count + c.count
                    t.conns.append(c)

    @property
    def damage(self) -> list[tuple[Path, Damage]]:
        return [(f.path, d) for f in self.files for d in f.damage]

    def messages(self, topics: set[str]) -> Iterator[tuple[Conn, int, Any]]:
        """(conn, log_time_ns, raw) of the given topics, merged across files in log-time order."""
        gens = []
        for i, f in enumerate(self.files):
            conns = {c.cid: c for c in f.connections() if c.topic in topics}
            if not conns:
                continue
            gens.append(_tagged(f, i, conns))
        for t, _i, conn, raw in heapq.merge(*gens, key=lambda x: (x[0], x[1])):
            yield conn, t, raw
