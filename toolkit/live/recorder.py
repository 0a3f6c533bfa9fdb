"""``--record run.mcap``: every message received and sent, as MCAP with ROS 2 schemas and CDR.

The file is written by the simulator's MCAP sink (``toolkit.sim.sinks``): into a temporary sibling,
renamed into place only by ``close``, so an interrupted run never leaves half a file; ``aptk ingest``
reads it like any ROS 2 log. Messages are written with the log time of their header stamp (TF: the
first transform's; ``/clock``: its value; others: the robot clock when they passed), so the ingest's
clock needs no shift. A message that did not decode is not written (it is counted in the status).
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

from ..atomic import check_output_path
from ..sim.sinks import open_sink


def log_time(msg, fallback_ns: int) -> int:
    header = getattr(msg, "header", None)
    if header is not None:
        return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
    transforms = getattr(msg, "transforms", None)
    if transforms:
        st = transforms[0].header.stamp
        return int(st.sec) * 1_000_000_000 + int(st.nanosec)
    clock = getattr(msg, "clock", None)
    if clock is not None:
        return int(clock.sec) * 1_000_000_000 + int(clock.nanosec)
    return int(fallback_ns)


class Recorder:
    def __init__(self, path: str | Path, *, force: bool = False) -> None:
        self.path = check_output_path(path, what="--record", force=force)
        self.sink: Any = open_sink("mcap", self.path, "lz4")  # raw images: lz4 chunks cost little CPU
        self.handles: dict[str, Any] = {}
        self.lock = threading.Lock()
        self.closed = False
        self.messages = 0

    def write(self, topic: str, msgtype: str, msg, fallback_ns: int | None) -> None:
        with self.lock:
            if self.closed:
                return
            h = self.handles.get(topic)
            if h is None:
                h = self.handles[topic] = self.sink.add(topic, msgtype)
            self.sink.write(h, log_time(msg, fallback_ns or 0), msg)
            self.messages += 1

    def close(self) -> None:
        with self.lock:
            if not self.closed:
                self.closed = True
                self.sink.close()

    def abort(self) -> None:
        with self.lock:
            if not self.closed:
                self.closed = True
                self.sink.abort()
