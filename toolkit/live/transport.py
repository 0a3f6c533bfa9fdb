"""The transport interface the live processes use, and its Zenoh implementation.

A transport moves bytes: ``publish(topic, data)``, ``subscribe(topic, callback)``, and a request /
response pair (``serve`` on one side, ``request`` on the other) for the arm. Types are the codec's
business; the newest value per topic is the frame assembler's. Topics are ROS 2 names; the Zenoh
implementation maps them to keys the way zenoh-bridge-ros2dds does (``topics.key_of``).

Endpoints are Zenoh locators, ``tcp/127.0.0.1:7447``. The robot side is a Zenoh router listening on
its endpoint (as zenoh-bridge-ros2dds runs by default); the pipeline, viewers and tests are clients
of it, so each reaches the others through the robot. Multicast and gossip scouting are off: nodes
find each other only through the endpoints given, so tests on one machine never cross-talk. A client
waits at most ``wait_s`` for its router (``aptk live run --connect-timeout``; an attempt that hangs on
a host that drops packets or on a port that is not a Zenoh router's ends by then too) and reconnects
by itself when the robot restarts.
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
    def publish(self, topic: str, data: bytes | bytearray) -> None: ...

    def subscribe(self, topic: str, callback: Callable[[str, bytes], None]) -> None: ...

    def serve(self, service: str) -> Callable[[], Request | None]: ...

    def request(self, service: str, data: bytes | bytearray, timeout_s: float) -> bytes | None: ...

    def close(self) -> None: ...


@dataclass
class _ZenohRequest:
    query: Any  # zenoh.Query
    payload: bytes

    def reply(self, data: bytes) -> None:
        self.query.reply(self.query.key_expr, data)
        self.query.drop()  # the final reply: the querier stops waiting


def _open(zenoh, cfg, wait_s: float, where: str, router: bool):
    """A client gives Zenoh the whole wait (``connect/timeout_ms``: Zenoh retries the endpoints and ends
    every attempt by then, one that hangs on a silent listener or a dropped SYN included); a router
    whose port is still held (a restarted robot) tries again until ``wait_s`` has passed."""
    deadline = time.monotonic() + wait_s
    while True:
        try:
            return zenoh.open(cfg)
        except zenoh.ZError as e:
            why = str(e).split(" at /")[0].strip()  # Zenoh appends its source location
            if not router:
                raise ConfigError(f"no Zenoh router answered at {where} within {wait_s:g} s ({why}); is `aptk live robot` "
                                  "(or zenoh-bridge-ros2dds) running there? --connect-timeout sets the wait") from None
            if time.monotonic() >= deadline:
                raise ConfigError(f"cannot listen on {where} (tried for {wait_s:g} s): {why}") from None
            time.sleep(0.3)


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
        if not router:
            cfg.insert_json5("connect/timeout_ms", str(max(1, int(wait_s * 1000))))
            # tries within the wait, and after a robot restart, at most 1 s apart (Zenoh's default: 4 s)
            cfg.insert_json5("connect/retry", "{period_init_ms: 250, period_max_ms: 1000, period_increase_factor: 2}")
        self.session = _open(zenoh, cfg, float(wait_s), ", ".join(list(listen) + list(connect)), router)
        self.namespace = namespace
        self._pubs: dict[str, Any] = {}
        self._keep: list[Any] = []
        self._lock = threading.Lock()

    def _key(self, topic: str) -> str:
        return key_of(topic, self.namespace)

    def publish(self, topic: str, data: bytes | bytearray) -> None:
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

    def request(self, service: str, data: bytes | bytearray, timeout_s: float) -> bytes | None:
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
