"""Log writers behind one small interface: ROS 1 bag, ROS 2 bag (MCAP storage), plain MCAP file.

``open_sink(fmt, path)`` returns a sink with ``add(topic, msgtype, latched=False) -> handle``,
``write(handle, log_ns, msg)`` and ``close()``. Files are written into a temporary sibling and
renamed into place when complete, so an interrupted recording never leaves half a bag.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from ..atomic import normal_mode, replace_dir, replace_file, temp_name
from ..errors import ConfigError
from .messages_ros import RosMessages

FORMATS = ("ros1", "ros2-mcap", "mcap")
COMPRESSIONS = ("none", "lz4", "bz2", "zstd")


class _Sink:
    def __init__(self, final: Path) -> None:
        self.final = final
        self.msgs: RosMessages
        self.counts: dict[str, int] = {}

    def write(self, handle, log_ns: int, msg) -> None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def abort(self) -> None:
        raise NotImplementedError


class _RosbagsSink(_Sink):
    """A sink over a rosbags writer (ROS1 or ROS 2); handles are (connection, msgtype, topic)."""

    def write(self, handle, log_ns: int, msg) -> None:
        conn, msgtype, topic = handle
        self.w.write(conn, int(log_ns), self.msgs.serialize(msg, msgtype))
        self.counts[topic] = self.counts.get(topic, 0) + 1


class Ros1Sink(_RosbagsSink):
    def __init__(self, final: Path, compression: str) -> None:
        from rosbags.rosbag1 import Writer

        super().__init__(final)
        self.msgs = RosMessages(1)
        fd, name = tempfile.mkstemp(prefix=temp_name(final), dir=final.parent)
        os.close(fd)
        os.unlink(name)  # the writer wants to create the file itself
        self.tmp = Path(name)
        self.w = Writer(self.tmp)
        if compression == "lz4":
            self.w.set_compression(Writer.CompressionFormat.LZ4)
        elif compression == "bz2":
            self.w.set_compression(Writer.CompressionFormat.BZ2)
        elif compression != "none":
            raise ConfigError(f"--compression {compression!r} is not available for ROS 1 bags; use none, lz4 or bz2")
        self.w.open()

    def add(self, topic: str, msgtype: str, latched: bool = False):
        conn = self.w.add_connection(topic, msgtype, typestore=self.msgs.ts, latching=1 if latched else None)
        return (conn, msgtype, topic)

    def close(self) -> None:
        self.w.close()
        replace_file(self.tmp, self.final)

    def abort(self) -> None:
        try:
            self.w.close()
        except Exception:  # noqa: BLE001  (cleanup after another error)
            pass
        self.tmp.unlink(missing_ok=True)


class Ros2McapSink(_RosbagsSink):
    """A rosbag2 directory (metadata.yaml + NAME_0.mcap), built under a temporary parent directory."""

    def __init__(self, final: Path, compression: str) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer

        super().__init__(final)
        if compression != "none":
            raise ConfigError("--compression is only available for ros1 and mcap recordings")
        self.msgs = RosMessages(2)
        self.tmpdir = Path(tempfile.mkdtemp(prefix=temp_name(final), dir=final.parent))
        self.tmp = self.tmpdir / final.name  # same name, so the storage file is NAME_0.mcap
        self.w = Writer(self.tmp, version=8, storage_plugin=StoragePlugin.MCAP)
        self.w.open()

    def add(self, topic: str, msgtype: str, latched: bool = False):
        qos = (_latched_qos(),) if latched else ()
        conn = self.w.add_connection(topic, msgtype, typestore=self.msgs.ts, offered_qos_profiles=qos)
        return (conn, msgtype, topic)

    def close(self) -> None:
        self.w.close()
        replace_dir(self.tmp, self.final)  # the caller checked that an existing final is a bag it may replace
        shutil.rmtree(self.tmpdir, ignore_errors=True)

    def abort(self) -> None:
        shutil.rmtree(self.tmpdir, ignore_errors=True)


class McapSink(_Sink):
    """A plain MCAP file with ROS 2 schemas (ros2msg) and CDR messages."""

    def __init__(self, final: Path, compression: str) -> None:
        from mcap.writer import CompressionType, Writer

        super().__init__(final)
        self.msgs = RosMessages(2)
        fd, name = tempfile.mkstemp(prefix=temp_name(final), dir=final.parent)
        self.tmp = Path(name)
        normal_mode(self.tmp)  # 0644 like the bags, not mkstemp's 0600
        self.f = os.fdopen(fd, "wb")
        comp = {"none": CompressionType.NONE, "lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD}.get(compression)
        if comp is None:
            raise ConfigError(f"--compression {compression!r} is not available for MCAP; use none, lz4 or zstd")
        self.w = Writer(self.f, compression=comp)
        self.w.start(profile="ros2", library="aptk")
        self.schemas: dict[str, int] = {}
        self.seq: dict[int, int] = {}

    def add(self, topic: str, msgtype: str, latched: bool = False):
        if msgtype not in self.schemas:
            name = msgtype  # e.g. sensor_msgs/msg/Image, as ROS 2 tools name schemas
            self.schemas[msgtype] = self.w.register_schema(name=name, encoding="ros2msg", data=self.msgs.msgdef(msgtype).encode())
        meta = {"offered_qos_profiles": _TRANSIENT_LOCAL} if latched else {}
        ch = self.w.register_channel(topic=topic, message_encoding="cdr", schema_id=self.schemas[msgtype], metadata=meta)
        return (ch, msgtype, topic)

    def write(self, handle, log_ns: int, msg) -> None:
        ch, msgtype, topic = handle
        seq = self.seq.get(ch, 0)
        self.seq[ch] = seq + 1
        self.w.add_message(channel_id=ch, log_time=int(log_ns), data=self.msgs.serialize(msg, msgtype), publish_time=int(log_ns), sequence=seq)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def close(self) -> None:
        self.w.finish()
        self.f.close()
        replace_file(self.tmp, self.final)

    def abort(self) -> None:
        try:
            self.f.close()
        finally:
            self.tmp.unlink(missing_ok=True)


_TRANSIENT_LOCAL = (
    "- history: 1\n  depth: 1\n  reliability: 1\n  durability: 1\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n"
    "  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n  liveliness_lease_duration:\n"
    "    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false\n"
)


def _latched_qos():
    """Transient-local, reliable, keep-last 1: how tf_static and other latched topics are offered."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    inf = QosTime(2147483647, 4294967295)
    return Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, inf, inf,
               QosLiveliness.AUTOMATIC, inf, False)


def open_sink(fmt: str, path: str | os.PathLike, compression: str = "none") -> _Sink:
    if fmt not in FORMATS:
        raise ConfigError(f"unknown recording format {fmt!r}; formats are {', '.join(FORMATS)}")
    if compression not in COMPRESSIONS:
        raise ConfigError(f"unknown compression {compression!r}; choose from {', '.join(COMPRESSIONS)}")
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "ros1":
        return Ros1Sink(final, compression)
    if fmt == "ros2-mcap":
        return Ros2McapSink(final, compression)
    return McapSink(final, compression)
