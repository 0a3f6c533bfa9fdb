"""The bounded store of past observations that adaptive perception re-analyses with new detectors.

Every ``stride``-th frame is kept with its poses, odometry and the classes mapped when it was seen.
Images stay as the frame's lazy source when it has one (a dataset reference, decoded on demand);
in-memory images are kept PNG-compressed (lossless; depth as 16-bit millimetres, as a RealSense
publishes it). When the store is full, every second keyframe is dropped and the stride doubles, so
the store always spans the whole run evenly in at most ``capacity`` entries.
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


def _unpng_depth(b: bytes) -> np.ndarray:
    return _unpng(b).astype(np.float32) / 1000.0


@dataclass
class Keyframe:
    stamp_ns: int
    index: int
    intrinsics: CameraIntrinsics
    camera_pose: Transform
    base_pose: Transform
    odom: Transform  # odom <- base_link at this frame
    mapped: frozenset[str]  # classes whose detectors already ran on it
    rgb: Callable[[], np.ndarray] | bytes
    depth: Callable[[], np.ndarray] | bytes
    ground_truth: Any = None  # the frame's /sim/ground_truth dict when it has one (small)

    def frame(self) -> Frame:
        rgb, depth = self.rgb, self.depth
        rgb_src = rgb if callable(rgb) else partial(_unpng, rgb)
        depth_src = depth if callable(depth) else partial(_unpng_depth, depth)
        return Frame(self.stamp_ns, self.intrinsics, self.camera_pose, self.base_pose, rgb_src, depth_src,
                     ground_truth=self.ground_truth, index=self.index)

    @property
    def nbytes(self) -> int:
        return sum(len(x) for x in (self.rgb, self.depth) if isinstance(x, bytes))


class KeyframeStore:
    """At most ``capacity`` keyframes, evenly spread over the run (see the module docstring)."""

    def __init__(self, stride: int = 5, capacity: int = 200) -> None:
        self.stride = max(1, int(stride))
        self.capacity = max(2, int(capacity))
        self._items: list[Keyframe] = []
        self._offered = 0

    def __len__(self) -> int:
        return len(self._items)

    def __iter__(self) -> Iterator[Keyframe]:
        return iter(list(self._items))

    @property
    def nbytes(self) -> int:
        return sum(k.nbytes for k in self._items)

    def offer(self, frame: Frame, odom: Transform, mapped: frozenset[str]) -> bool:
        """Keep ``frame`` if it falls on the stride; return whether it was kept."""
        n = self._offered
        self._offered += 1
        if n % self.stride:
            return False
        if len(self._items) >= self.capacity:
            self._items = self._items[::2]
            self.stride *= 2
            if n % self.stride:
                return False
        rgb: Callable[[], np.ndarray] | bytes
        rgb = frame.rgb_source if callable(frame.rgb_source) else _png(np.ascontiguousarray(frame.rgb))
        depth: Callable[[], np.ndarray] | bytes
        if callable(frame.depth_source):
            depth = frame.depth_source
        else:
            mm = np.clip(np.nan_to_num(np.asarray(frame.depth, dtype=np.float64)) * 1000.0 + 0.5, 0, 65535)
            depth = _png(mm.astype(np.uint16))
        self._items.append(
            Keyframe(frame.stamp_ns, frame.index, frame.intrinsics, frame.camera_pose, frame.base_pose, odom, frozenset(mapped), rgb, depth,
                     frame.ground_truth)
        )
        return True

    def mark_mapped(self, classes) -> None:
        """Record that ``classes`` have now been analysed on every stored keyframe."""
        for k in self._items:
            k.mapped = k.mapped | frozenset(classes)
