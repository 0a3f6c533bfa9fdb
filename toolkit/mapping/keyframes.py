"""The bounded store of past observations that adaptive perception re-analyses with new detectors.

Every ``stride``-th frame is kept with its poses, odometry and the classes mapped when it was seen.
Images stay as the frame's lazy source when it has one (a dataset reference, decoded on demand);
in-memory images are kept PNG-compressed (lossless; depth as 16-bit millimetres, as a RealSense
publishes it). The newest keyframe waits raw until ``compress`` (the live node calls it once the
cycle's command is out, so the few milliseconds of PNG encoding are not in a frame's latency) or
the next ``offer``; lossless either way, so what re-analysis reads is the same. When the store is
full, every second keyframe is dropped and the stride doubles, so the store always spans the whole
run evenly in at most ``capacity`` entries.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Any, Callable, Iterator

import cv2
import numpy as np

from ..messages import CameraIntrinsics, Frame
from ..transforms import Transform


def _png(a: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", a)
    if not ok:
        raise ValueError("png encoding failed")
    return buf.tobytes()


def _unpng(b: bytes) -> np.ndarray:
    a = cv2.imdecode(np.frombuffer(b, np.uint8), cv2.IMREAD_UNCHANGED)
    if a is None:
        raise ValueError("png decoding failed")
    return a


def _mm_to_m(mm: np.ndarray) -> np.ndarray:
    return mm.astype(np.float32) / 1000.0


def _unpng_depth(b: bytes) -> np.ndarray:
    return _mm_to_m(_unpng(b))


@dataclass
class Keyframe:
    stamp_ns: int
    index: int
    intrinsics: CameraIntrinsics
    camera_pose: Transform
    base_pose: Transform
    odom: Transform  # odom <- base_link at this frame
    mapped: frozenset[str]  # classes whose detectors already ran on it
    rgb: Callable[[], np.ndarray] | bytes | np.ndarray  # an array: raw until compressed
    depth: Callable[[], np.ndarray] | bytes | np.ndarray  # ... uint16 millimetres
    ground_truth: Any = None  # the frame's /sim/ground_truth dict when it has one (small)

    def frame(self) -> Frame:
        rgb, depth = self.rgb, self.depth
        rgb_src = rgb if callable(rgb) else partial(_unpng, rgb) if isinstance(rgb, bytes) else partial(np.copy, rgb)
        depth_src = (depth if callable(depth) else partial(_unpng_depth, depth) if isinstance(depth, bytes)
                     else partial(_mm_to_m, depth))
        return Frame(self.stamp_ns, self.intrinsics, self.camera_pose, self.base_pose, rgb_src, depth_src,
                     ground_truth=self.ground_truth, index=self.index)

    @property
    def raw(self) -> bool:
        return isinstance(self.rgb, np.ndarray) or isinstance(self.depth, np.ndarray)

    def compress(self) -> None:
        if isinstance(self.rgb, np.ndarray):
            self.rgb = _png(self.rgb)
        if isinstance(self.depth, np.ndarray):
            self.depth = _png(self.depth)

    @property
    def nbytes(self) -> int:
        return sum(len(x) if isinstance(x, bytes) else x.nbytes for x in (self.rgb, self.depth) if not callable(x))


class KeyframeStore:
    """At most ``capacity`` keyframes, evenly spread over the run (see the module docstring)."""

    def __init__(self, stride: int = 5, capacity: int = 200) -> None:
        self.stride = max(1, int(stride))
        self.capacity = max(2, int(capacity))
        self._items: list[Keyframe] = []
        self._offered = 0
        self._raw: list[Keyframe] = []  # kept, not yet compressed

    def __len__(self) -> int:
        return len(self._items)

    def __iter__(self) -> Iterator[Keyframe]:
        return iter(list(self._items))

    @property
    def nbytes(self) -> int:
        return sum(k.nbytes for k in self._items)

    def compress(self) -> int:
        """PNG-compress the keyframes kept raw since the last call; returns how many."""
        n = len(self._raw)
        for k in self._raw:
            k.compress()
        self._raw = []
        return n

    def offer(self, frame: Frame, odom: Transform, mapped: frozenset[str]) -> bool:
        """Keep ``frame`` if it falls on the stride; return whether it was kept."""
        self.compress()
        n = self._offered
        self._offered += 1
        if n % self.stride:
            return False
        if len(self._items) >= self.capacity:
            self._items = self._items[::2]
            self.stride *= 2
            if n % self.stride:
                return False
        rgb: Callable[[], np.ndarray] | np.ndarray
        rgb = frame.rgb_source if callable(frame.rgb_source) else np.array(frame.rgb, order="C")
        depth: Callable[[], np.ndarray] | np.ndarray
        if callable(frame.depth_source):
            depth = frame.depth_source
        else:
            mm = np.clip(np.nan_to_num(np.asarray(frame.depth, dtype=np.float64)) * 1000.0 + 0.5, 0, 65535)
            depth = mm.astype(np.uint16)
        kf = Keyframe(frame.stamp_ns, frame.index, frame.intrinsics, frame.camera_pose, frame.base_pose, odom, frozenset(mapped), rgb,
                      depth, frame.ground_truth)
        self._items.append(kf)
        if kf.raw:
            self._raw.append(kf)
        return True

    def mark_mapped(self, classes) -> None:
        """Record that ``classes`` have now been analysed on every stored keyframe."""
        for k in self._items:
            k.mapped = k.mapped | frozenset(classes)
