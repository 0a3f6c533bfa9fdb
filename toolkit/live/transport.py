"""The transport interface the live processes use, and its Zenoh implementation.

A transport moves bytes: ``publish(topic, data)``, ``subscribe(topic, callback)``, and a request /
response pair (``serve`` on one side, ``request`` on the other) for the arm. Types are the codec's
business; the newest value per topic is the frame assembler's. Topics are ROS 2 names; the Zenoh
implementation maps them to keys the way zenoh-bridge-ros2dds does (``topics.key_of``).

Endpoints are Zenoh locators, ``tcp/127.0.0.1:7447``. The robot side is a Zenoh router listening on
its endpoint (as zenoh-bridge-ros2dds runs by default); the pipeline, viewers and tests are clients
of it, so each reaches the others through the robot. Multicast and gossip scouting are off: nodes
find each other only through the endpoints given, so tests on one machine never cross-talk. A client
waits for its router to come up (``wait_s``) and reconnects by itself when the robot restarts.
"""

from __future__ import annotations

import json
import queue
import re
import socket
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Protocol, Sequence

from ..errors import ConfigError
from .topics import BULK, key_of

_LOCATOR = re.compile(r"^(tcp|udp)/(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.\-]+):(\d{1,5})$")


def check_endpoint(endpoint: str, flag: str) -> str:
    m = _LOCATOR.match(endpoint.strip())
    if not m or not 0 < int(m.group(3)) < 65536:
        raise ConfigError(f"{flag} {endpoint!r}: expected a Zenoh locator such as tcp/127.0.0.1:7447")
    return endpoint.strip()


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port nobody listens on right now (for tests and the demo on loopback)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


class Request(Protocol):
    payload: bytes

    def reply(self, data: bytes) -> None: ...


class Transport(Protocol):
    def publish(self, topic: str, data: bytes) -> None: ...

    def subscribe(self, topic: str, callback: Callable[[str, bytes], None]) -> None: ...

    def serve(self, service: str) -> Callable[[], Request | None]: ...

    def request(self, service: str, data: bytes, timeout_s: float) -> bytes | None: ...

    def close(self) -> None: ...


@dataclass
class _ZenohRequest:
    query: Any  # zenoh.Query
    payload: bytes

    def reply(self, data: bytes) -> None:
        self.query.reply(self.query.key_expr, data)
        self.query.drop()  # the final reply: the querier stops waiting


class ZenohTransport:
    """A Zenoh session: a router on ``listen`` endpoints (the robot), or a client of ``connect`` ones."""

    def __init__(self, *, listen: Sequence[str] = (), connect: Sequence[str] = (), namespace: str = "/",
                 router: bool = False, wait_s: float = 60.0) -> None:
        import zenoh

        self._z = zenoh
        cfg = zenoh.Config()
        # the robot side is a router (as zenoh-bridge-ros2dds runs by default): every peer that connects
        # to it (the pipeline, a viewer, a test) reaches every other one through it
        cfg.insert_json5("mode", '"router"' if router else '"client"')
        cfg.insert_json5("scouting/multicast/enabled", "false")
        cfg.insert_json5("scouting/gossip/enabled", "false")
        cfg.insert_json5("listen/endpoints", json.dumps([check_endpoint(e, "--listen") for e in listen]))
        cfg.insert_json5("connect/endpoints", json.dumps([check_endpoint(e, "--connect") for e in connect]))
        deadline = time.monotonic() + wait_s
        while True:  # a client cannot open without its router: wait for the robot to come up
            try:
                self.session = zenoh.open(cfg)
                break
            except zenoh.ZError as e:
                if time.monotonic() >= deadline:
                    where = ", ".join(list(listen) + list(connect))
                    raise ConfigError(f"cannot open a Zenoh session on {where} (waited {wait_s:.0f} s): {e}") from None
                time.sleep(0.3)
        self.namespace = namespace
        self._pubs: dict[str, Any] = {}
        self._keep: list[Any] = []
        self._lock = threading.Lock()

    def _key(self, topic: str) -> str:
        return key_of(topic, self.namespace)

    def publish(self, topic: str, data: bytes) -> None:
        with self._lock:
            pub = self._pubs.get(topic)
            if pub is None:
                z = self._z
                if topic in BULK:
                    pub = self.session.declare_publisher(self._key(topic), congestion_control=z.CongestionControl.DROP,
                                                         priority=z.Priority.DATA)
                else:
                    pub = self.session.declare_publisher(self._key(topic), congestion_control=z.CongestionControl.BLOCK,
                                                         priority=z.Priority.INTERACTIVE_HIGH)
                self._pubs[topic] = pub
        pub.put(data)

    def subscribe(self, topic: str, callback: Callable[[str, bytes], None]) -> None:
        def on_sample(sample, topic=topic):
            callback(topic, sample.payload.to_bytes())

        self._keep.append(self.session.declare_subscriber(self._key(topic), on_sample))

    def serve(self, service: str) -> Callable[[], _ZenohRequest | None]:
        """Requests arrive in a queue; the caller polls it from its own loop and replies when done."""
        q: "queue.Queue[_ZenohRequest]" = queue.Queue(maxsize=16)

        def on_query(query):
            p = query.payload
            try:
                q.put_nowait(_ZenohRequest(query, p.to_bytes() if p is not None else b""))
            except queue.Full:
                query.reply_err(b"busy")

        self._keep.append(self.session.declare_queryable(self._key(service), on_query))

        def poll() -> _ZenohRequest | None:
            try:
                return q.get_nowait()
            except queue.Empty:
                return None

        return poll

    def request(self, service: str, data: bytes, timeout_s: float) -> bytes | None:
        replies = self.session.get(self._key(service), payload=data, timeout=float(timeout_s))
        for reply in replies:
            if reply.ok is not None:
                return reply.ok.payload.to_bytes()
        return None

    def close(self) -> None:
        for k in self._keep:
            try:
                k.undeclare()
            except Exception:  # noqa: BLE001  (closing anyway)
                pass
        self._keep.clear()
        try:
            self.session.close()
        except Exception:  # noqa: BLE001
            pass
