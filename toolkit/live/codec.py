"""CDR in and out through the rosbags ROS 2 typestore: the message definitions the ingest and the
recorder use (``toolkit.sim.messages_ros.RosMessages``), so logs and live data share one decoding path.

``decode`` never raises anything but ``Undecodable``, whose ``reason`` is the counter a bad message
is counted under (truncated or corrupt CDR, an unknown type, a wrong encapsulation header).
"""

from __future__ import annotations

from typing import Any, cast

from ..sim.messages_ros import RosMessages

# The CDR encapsulation headers a ROS 2 sample may carry: plain CDR big or little endian.
_HEADERS = (b"\x00\x00", b"\x00\x01")


class Undecodable(Exception):
    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(reason, detail)
        self.reason, self.detail = reason, detail


class Codec:
    """Build (``msgs``: the recorder's message builders), serialize and deserialize ROS 2 messages."""

    def __init__(self) -> None:
        self.msgs = RosMessages(2)
        self.ts = self.msgs.ts
        self.T = self.msgs.T

    def encode(self, msg: Any, msgtype: str) -> bytearray:
        """CDR of ``msg``: the serializer's own buffer, not a copy of it (a transport takes a bytearray
        as it takes bytes; the 0.4 MB of an RGB-D frame is copied once less)."""
        return cast(bytearray, self.ts.serialize_cdr(msg, msgtype).obj)

    def decode(self, data: bytes, msgtype: str) -> Any:
        if msgtype not in self.ts.types:
            raise Undecodable("unknown_type", msgtype)
        if len(data) < 4 or bytes(data[:2]) not in _HEADERS:
            raise Undecodable("bad_header", f"{len(data)} bytes")
        try:
            # a memoryview: rosbags slices the payload past its header, and arrays (the images' pixels)
            # come out as numpy views of the received bytes, not copies
            return self.ts.deserialize_cdr(memoryview(data), msgtype)
        except Exception as e:  # noqa: BLE001  (rosbags raises several types for damaged bytes)
            raise Undecodable("corrupt_cdr", f"{msgtype}: {e}"[:200]) from None

    # -- small messages the live topics add to the recorder's set ------------------------------------
    def twist(self, v: float, w: float):
        V = self.T["geometry_msgs/msg/Vector3"]
        return self.T["geometry_msgs/msg/Twist"](linear=V(x=float(v), y=0.0, z=0.0), angular=V(x=0.0, y=0.0, z=float(w)))

    def clock(self, ns: int):
        return self.T["rosgraph_msgs/msg/Clock"](clock=self.msgs.time(ns))

    def boolean(self, value: bool):
        return self.T["std_msgs/msg/Bool"](data=bool(value))
