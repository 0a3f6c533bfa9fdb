"""The newest synchronized frame from the latest messages: newest wins, nothing queues up.

Every message is decoded in the transport's thread as it arrives (``Codec.decode``) and kept in a
small bounded buffer per topic: TF samples and odometry for a few seconds, the last few scans and
depth images, the one newest RGB image. ``take(after_ns)`` builds a ``Frame`` from the newest RGB
image stamped after ``after_ns`` whose depth, TF and camera_info are there, exactly as the ingest
builds a dataset frame (``ingest.sync`` TF buffer and interpolation, ``ingest.convert`` checks,
``dataset.reader`` pixel decoding), so a recording replays to the same frames. An RGB image that is
replaced before the pipeline took it is a dropped frame (counted).

Bad input is counted and skipped, never raised: undecodable CDR (by reason), a stamp more than
``FUTURE_NS`` ahead of the robot clock ("future"), an image older than the newest one ("out_of_order"),
and a clock that goes back by more than ``CLOCK_JUMP_NS`` ("clock_jump": the buffers are cleared,
the robot restarted without its state).
"""

from __future__ import annotations

import json
import threading
import time
from bisect import bisect_left
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..dataset.reader import decode_color, decode_depth
from ..ingest.convert import Malformed, camera_info_row, image_job, odometry_row, scan_row, stamp_ns, tf_rows
from ..ingest.sync import SyncPolicy, TfBuffer, sample
from ..messages import CameraIntrinsics, Frame, LaserScan
from ..sim.messages_ros import CAMERA_INFO, IMAGE, ODOMETRY, SCAN, STRING, TF
from ..sim.record import TOPIC_DEPTH, TOPIC_INFO, TOPIC_INSTRUCTION, TOPIC_ODOM, TOPIC_RGB, TOPIC_SCAN, TOPIC_TF, \
    TOPIC_TF_STATIC, TOPIC_WORLD
from ..transforms import Transform
from .codec import Codec, Undecodable
from .topics import BOOL, CLOCK, TOPIC_CLOCK, TOPIC_ESTOP

POLICY = SyncPolicy()
FUTURE_NS = 2_000_000_000
CLOCK_JUMP_NS = 1_000_000_000
CLOCK_WINDOW_S = 0.25  # wall seconds of /clock messages the robot clock is anchored in (the least delayed of them)
CLOCKS_KEPT = 32
TF_KEEP_NS = 5_000_000_000
SUBSCRIBED = {TOPIC_CLOCK: CLOCK, TOPIC_RGB: IMAGE, TOPIC_DEPTH: IMAGE, TOPIC_INFO: CAMERA_INFO, TOPIC_ODOM: ODOMETRY,
              TOPIC_SCAN: SCAN, TOPIC_TF: TF, TOPIC_TF_STATIC: TF, TOPIC_WORLD: STRING, TOPIC_INSTRUCTION: STRING,
              TOPIC_ESTOP: BOOL}


class Series:
    """Stamped poses of one stream in stamp order, the last ``keep_ns`` (and at most ``maxlen``) of them.

    ``window(t)`` is the two samples ``ingest.sync.sample`` would use for time ``t`` out of all of
    them (the pair around ``t``, or the two at the end it falls beyond), so sampling the window gives
    bit for bit what sampling the whole series gives, without copying the whole series per frame.
    """

    def __init__(self, keep_ns: int, maxlen: int) -> None:
        self.keep_ns, self.maxlen = int(keep_ns), int(maxlen)
        self.stamps: list[int] = []
        self.poses: list[list[float]] = []

    def __len__(self) -> int:
        return len(self.stamps)

    def last(self) -> int | None:
        return self.stamps[-1] if self.stamps else None

    def append(self, stamp: int, pose: list[float]) -> bool:
        """Add a sample newer than the newest; False (not kept) for a repeated or older stamp."""
        if self.stamps and stamp <= self.stamps[-1]:
            return False
        self.stamps.append(int(stamp))
        self.poses.append(pose)
        cut = max(bisect_left(self.stamps, stamp - self.keep_ns), len(self.stamps) - self.maxlen)
        if cut > 0:
            del self.stamps[:cut], self.poses[:cut]
        return True

    def clear(self) -> None:
        self.stamps.clear()
        self.poses.clear()

    def window(self, t: int) -> tuple[list[int], list[list[float]]]:
        n = len(self.stamps)
        lo = max(0, min(bisect_left(self.stamps, t) - 1, n - 2))
        return self.stamps[lo:lo + 2], self.poses[lo:lo + 2]


@dataclass
class Counters:
    received: dict[str, int] = field(default_factory=dict)
    bad: dict[str, int] = field(default_factory=dict)  # reason -> count
    dropped_frames: int = 0

    def bad_total(self) -> int:
        return sum(self.bad.values())


class Latest:
    """What the pipeline knows of the robot now. Thread-safe; ``on_message`` is the transport callback."""

    def __init__(self, codec: Codec | None = None, *, on_raw=None) -> None:
        self.codec = codec or Codec()
        self.on_raw = on_raw  # (topic, msgtype, data, msg) of every message that decoded: the recorder
        self.lock = threading.Condition()
        self.counters = Counters()
        self.clock_ns: int | None = None  # the newest /clock
        self._clock_wall = 0.0
        self._rate = 1.0
        self._rate_ref: tuple[int, float] | None = None
        self._rate_new: float | None = None  # a rate estimate far from the rate, taken if the next agrees
        # the /clock messages of the last CLOCK_WINDOW_S (stamp, wall time received; at most CLOCKS_KEPT: 50 Hz
        # of robot time at --rate 2 is 25, and a burst after a stall needs no more) and the one of them that
        # came with the least delay (``_ref``): the robot clock runs on from it
        self._clocks: deque[tuple[int, float]] = deque(maxlen=CLOCKS_KEPT)
        self._ref: tuple[int, float] | None = None
        self.tf: dict[str, tuple[str, Series]] = {}
        self.tf_static: dict[str, tuple[str, list[float]]] = {}
        self._static_edges: dict | None = None  # tf_static as TfBuffer edges, until the next /tf_static
        self.odom = Series(TF_KEEP_NS, 250)
        self.scans: deque = deque(maxlen=8)
        self.depths: deque = deque(maxlen=6)
        self.info: dict | None = None
        self.rgb: tuple[int, dict] | None = None  # (stamp, the checked image: ingest.convert.image_job)
        self.rgb_taken = True
        self.rgb_seq = 0
        self.camera_ns: int | None = None  # newest image stamp
        self.odom_ns: int | None = None
        self.world: str | None = None
        self.instructions: deque = deque(maxlen=16)
        self.estop = False
        self.last_wall: float | None = None  # when anything last arrived from the robot
        self._topic = ""  # the topic being stored (for the counters' keys)

    # -- counters -------------------------------------------------------------------------------------
    def _count(self, table: dict[str, int], key: str) -> None:
        table[key] = table.get(key, 0) + 1

    def bad(self, reason: str) -> None:
        with self.lock:
            self._count(self.counters.bad, reason)

    # -- the robot clock ------------------------------------------------------------------------------
    def now_ns(self) -> int | None:
        """The robot clock now: the /clock of the last ``CLOCK_WINDOW_S`` that arrived with the least
        delay, run on at the rate the clock has been advancing; None before any /clock (a robot without
        simulated time is on the wall clock: ``_now_locked``).

        Not simply the newest /clock: a /clock can reach us late (the simulated robot sends the ones that
        fell due while it rendered a camera frame after that frame, 15-30 ms late), and run on from the
        newest the clock read that much behind, so a frame's age when taken and its latency read short
        (by 9-12 ms and 5-7 ms on average in ``bench.live_latency``'s runs). A /clock cannot arrive
        early, so the least delayed is the best anchor."""
        with self.lock:
            return None if self.clock_ns is None else self._now_locked()

    def _now_locked(self) -> int:
        if self.clock_ns is None:
            return time.time_ns()
        ns, wall = self._ref if self._ref is not None else (self.clock_ns, self._clock_wall)
        return ns + int((time.monotonic() - wall) * self._rate * 1e9)

    @property
    def rate(self) -> float:
        return self._rate

    def _on_clock(self, ns: int) -> None:
        wall = time.monotonic()
        if self.clock_ns is not None and ns < self.clock_ns - CLOCK_JUMP_NS:
            self._count(self.counters.bad, "clock_jump")
            self._reset_streams()
        self.clock_ns, self._clock_wall = ns, wall
        clocks = self._clocks
        clocks.append((ns, wall))
        while clocks[0][1] < wall - CLOCK_WINDOW_S:
            clocks.popleft()
        rate = self._rate * 1e9
        self._ref = max(clocks, key=lambda c: c[0] - c[1] * rate)  # the least delayed: the furthest ahead
        # the rate between two such anchors at least a second apart. An anchor just after a stall (of this
        # process or the robot's: the /clocks queued meanwhile arrive at once, all late) can be far off, and
        # so the rate between it and the next: a new rate within 5 % of the old is taken at once, any other
        # once the next estimate agrees with it (a robot restarted at another --rate)
        ref = self._ref
        if self._rate_ref is None or ref[0] < self._rate_ref[0]:
            self._rate_ref = ref
        elif ref[1] - self._rate_ref[1] >= 1.0:
            r = (ref[0] - self._rate_ref[0]) / 1e9 / (ref[1] - self._rate_ref[1])
            if r > 0:
                pending = self._rate_new
                if abs(r - self._rate) <= 0.05 * self._rate or (pending is not None and abs(r - pending) <= 0.01 * r):
                    self._rate, self._rate_new = r, None
                else:
                    self._rate_new = r
            self._rate_ref = ref

    def _reset_streams(self) -> None:
        self.tf.clear()
        self.odom.clear()
        self.scans.clear()
        self.depths.clear()
        self.rgb, self.rgb_taken, self.camera_ns, self.odom_ns = None, True, None, None
        self._rate_ref = self._rate_new = None
        self._clocks.clear()
        self._ref = None

    # -- messages -------------------------------------------------------------------------------------
    def on_message(self, topic: str, data: bytes) -> None:
        msgtype = SUBSCRIBED.get(topic)
        if msgtype is None:
            return self.bad("unknown_topic")
        try:
            msg = self.codec.decode(data, msgtype)
        except Undecodable as e:
            return self.bad(f"{e.reason} {topic}")
        try:
            with self.lock:
                self._topic = topic
                ok = self._store(topic, msgtype, msg)
                self._count(self.counters.received, topic)
                if ok:
                    self.last_wall = time.monotonic()
                self.lock.notify_all()
        except Malformed as e:
            return self.bad(f"{e.reason} {topic}")
        except (AttributeError, TypeError, ValueError, IndexError) as e:  # a message of the right type with odd content
            return self.bad(f"bad_{type(e).__name__.lower()} {topic}")
        if ok and self.on_raw is not None:
            self.on_raw(topic, msgtype, data, msg)

    def _fresh(self, stamp: int) -> bool:
        if stamp > self._now_locked() + FUTURE_NS:
            self._count(self.counters.bad, f"future {self._topic}")
            return False
        return True

    def _store(self, topic: str, msgtype: str, msg) -> bool:
        if topic == TOPIC_CLOCK:
            self._on_clock(int(msg.clock.sec) * 1_000_000_000 + int(msg.clock.nanosec))
            return True
        if topic in (TOPIC_TF, TOPIC_TF_STATIC):
            rows = tf_rows(msg, topic == TOPIC_TF_STATIC)
            for r in rows:
                if r["is_static"]:
                    self.tf_static[r["child_frame_id"]] = (r["frame_id"], r["transform"])
                    self._static_edges = None
                elif self._fresh(r["header_stamp_ns"]):
                    par, buf = self.tf.setdefault(r["child_frame_id"], (r["frame_id"], Series(TF_KEEP_NS, 400)))
                    buf.append(r["header_stamp_ns"], r["transform"])  # a repeated stamp (camera and odometry ticks share some) is not kept
            return True
        if topic == TOPIC_ODOM:
            st = stamp_ns(msg.header)
            if not self._fresh(st):
                return False
            if not self.odom.append(st, odometry_row(msg)["pose"]):
                self._count(self.counters.bad, f"out_of_order {topic}")
                return False
            self.odom_ns = st
            return True
        if topic == TOPIC_SCAN:
            st = stamp_ns(msg.header)
            if not self._fresh(st):
                return False
            self.scans.append((st, str(msg.header.frame_id).lstrip("/"), scan_row(msg)))
            return True
        if topic == TOPIC_INFO:
            self.info = camera_info_row(msg)
            return True
        if topic == TOPIC_DEPTH:
            st = stamp_ns(msg.header)
            if not self._fresh(st):
                return False
            self.depths.append((st, image_job(msg, "depth")))
            return True
        if topic == TOPIC_RGB:
            st = stamp_ns(msg.header)
            if not self._fresh(st):
                return False
            if self.rgb is not None and st <= self.rgb[0]:
                self._count(self.counters.bad, f"out_of_order {topic}")
                return False
            job = image_job(msg, "rgb")
            job["frame_id"] = str(msg.header.frame_id).lstrip("/")
            if not self.rgb_taken:
                self.counters.dropped_frames += 1
            self.rgb, self.rgb_taken, self.camera_ns = (st, job), False, st
            self.rgb_seq += 1
            return True
        if topic == TOPIC_WORLD:
            json.loads(msg.data)  # a world that does not parse is counted, not kept
            self.world = str(msg.data)
            return True
        if topic == TOPIC_INSTRUCTION:
            if str(msg.data).strip():
                self.instructions.append(str(msg.data).strip())
            return True
        if topic == TOPIC_ESTOP:
            self.estop = bool(msg.data)
            return True
        return False

    # -- frames ---------------------------------------------------------------------------------------
    def wait(self, timeout_s: float) -> None:
        with self.lock:
            self.lock.wait(timeout_s)

    def take(self, after_ns: int = -1) -> Frame | None:
        """The newest RGB frame stamped after ``after_ns`` with all its partners, or None (yet)."""
        with self.lock:
            if self.rgb is None or self.rgb_taken or self.rgb[0] <= after_ns or self.info is None:
                return None
            t, job = self.rgb
            depth = min(self.depths, key=lambda d: abs(d[0] - t), default=None)
            if depth is None or abs(depth[0] - t) > POLICY.max_depth_skew_ns:
                return None
            frame_id = job["frame_id"]
            if not self._tf_covers(frame_id, t):
                return None
            # the scan the ingest would pick from the whole log is known only once it cannot be a later one
            if self._scan_pending(t):
                return None
            buf = self._tf_buffer(t)
            root = buf.root_of(frame_id)
            tt = np.array([t], np.int64)
            path = buf.lookup_path(root, frame_id, tt) if root != frame_id else None
            cam = path[frame_id] if path is not None else None
            base = path["base_link"] if path is not None and "base_link" in path else buf.lookup(root, "base_link", tt)
            if cam is None or base is None or cam[1][0] > POLICY.max_pose_skew_ns:
                return None
            # odometry is interpolated when a sample after the stamp is here, else the newest is held
            # (within max_pose_skew): waiting for the next sample would only make the frame older
            odom = None
            if len(self.odom):
                st, ps = self.odom.window(t)
                p, skew = sample(np.asarray(st, np.int64), np.asarray(ps, np.float64), tt, POLICY.interpolate)
                if skew[0] <= POLICY.max_pose_skew_ns:
                    odom = Transform.from_pose7(p[0])
            scan = self._scan_at(t, buf)
            info = self.info
            self.rgb_taken = True
            seq = self.rgb_seq
        intr = CameraIntrinsics(int(info["width"]), int(info["height"]), info["k"][0], info["k"][4], info["k"][2], info["k"][5])
        rgb = decode_color({"format": "raw", "encoding": job["encoding"], "width": job["width"], "height": job["height"],
                            "step": job["step"], "data": job["data"]})
        d = depth[1]
        dep = decode_depth({"format": "raw", "encoding": d["encoding"], "width": d["width"], "height": d["height"],
                            "step": d["step"], "data": d["data"], "depth_scale": 1.0 if d["encoding"] == "32FC1" else 0.001})
        return Frame(stamp_ns=int(t), intrinsics=intr, camera_pose=Transform.from_pose7(cam[0][0]),
                     base_pose=Transform.from_pose7(base[0][0]), rgb_source=rgb, depth_source=dep, scan=scan,
                     index=seq, odom_pose=odom)

    def _tf_buffer(self, t: int) -> TfBuffer:
        """The TF tree at ``t``: the static edges and, of each moving edge, the two samples a lookup at
        ``t`` interpolates between (``Series.window``: the same poses as the whole buffer gives), in the
        form ``TfBuffer``'s constructor would give them (``from_edges``: the series are sorted and
        unique already, each child has one parent), the static ones built once per /tf_static."""
        if not self.tf_static.keys() & self.tf.keys():
            if self._static_edges is None:
                self._static_edges = {c: (p, True, np.zeros(1, np.int64), np.array([pose], np.float64))
                                      for c, (p, pose) in self.tf_static.items()}
            edges = dict(self._static_edges)
            for c, (p, series) in self.tf.items():
                st, ps = series.window(t)
                if st:
                    edges[c] = (p, False, np.array(st, np.int64), np.array(ps, np.float64))
            return TfBuffer.from_edges(edges)
        return self._tf_buffer_rows(t)  # a frame that is both static and moving: the constructor settles which

    def _tf_buffer_rows(self, t: int) -> TfBuffer:
        """``_tf_buffer`` through ``TfBuffer``'s constructor, from rows as the ingest reads them."""
        rows: list[tuple[str, str, int, list[float], bool]] = [(c, p, 0, pose, True) for c, (p, pose) in self.tf_static.items()]
        for c, (p, series) in self.tf.items():
            st, ps = series.window(t)
            rows += [(c, p, s, pose, False) for s, pose in zip(st, ps)]
        child, parent = [r[0] for r in rows], [r[1] for r in rows]
        stamps, poses, static = [r[2] for r in rows], [r[3] for r in rows], [r[4] for r in rows]
        return TfBuffer(child, parent, np.asarray(stamps, np.int64), np.asarray(poses, np.float64).reshape(-1, 7),
                        np.asarray(static, bool))

    def _tf_covers(self, frame: str, t: int) -> bool:
        """Every moving edge from ``frame`` up the tree has a sample at or after ``t`` (so the pose is
        interpolated, as the ingest does with the whole log, not held from an older sample)."""
        seen = {frame}
        while frame != "map":  # the root lookups use when the chain reaches it (TfBuffer.root_of)
            if frame in self.tf_static and frame not in self.tf:
                frame = self.tf_static[frame][0]
            elif frame in self.tf:
                par, series = self.tf[frame]
                last = series.last()
                if last is None or last < t:
                    return False
                frame = par
            else:
                return True
            if frame in seen:
                return True
            seen.add(frame)
        return True

    def _scan_pending(self, t: int) -> bool:
        """A scan later than the newest could still be the nearest to ``t``: the newest is before ``t``
        and within the skew, and farther than half the scanner's period (``scan_time``) from it (a
        scanner at its period puts the next scan at least a period after the newest one)."""
        if not self.scans:
            return False
        st, _fid, row = self.scans[-1]
        gap = t - st
        if gap <= 0 or gap > POLICY.max_scan_skew_ns:
            return False
        period = row["scan_time"]
        return not (period > 0 and gap * 2 <= period * 1e9)

    def _scan_at(self, t: int, buf: TfBuffer) -> LaserScan | None:
        near = min(self.scans, key=lambda s: abs(s[0] - t), default=None)
        if near is None or abs(near[0] - t) > POLICY.max_scan_skew_ns:
            return None
        st, fid, row = near
        got = buf.lookup("base_link", fid, np.zeros(1, np.int64))
        sensor = Transform.from_pose7(got[0][0]) if got is not None else Transform()
        return LaserScan(int(st), row["angle_min"], row["angle_increment"], row["range_min"], row["range_max"],
                         row["ranges"], sensor)

    # -- staleness ------------------------------------------------------------------------------------
    def ages_s(self) -> tuple[float | None, float | None]:
        """(odometry age, camera age) in robot seconds; None when never received."""
        now = self.now_ns()
        with self.lock:
            if now is None:
                return None, None
            o = (now - self.odom_ns) / 1e9 if self.odom_ns is not None else None
            c = (now - self.camera_ns) / 1e9 if self.camera_ns is not None else None
            return o, c
