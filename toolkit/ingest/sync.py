"""Time synchronization: a TF buffer with interpolation, and the perception-frame index.

Everything here works on the small tables (stamps and poses), read back after the streaming pass,
so the images never have to be in memory. Poses are (N, 7) arrays: x, y, z, qx, qy, qz, qw.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import IngestError

MS = 1_000_000


@dataclass(frozen=True)
class SyncPolicy:
    """Which partners an RGB frame needs and how far apart they may be (recorded in info.json)."""

    max_depth_skew_ns: int = 20 * MS  # aligned depth shares the colour stamp on a RealSense; allow jitter
    max_pose_skew_ns: int = 100 * MS  # distance to the nearest TF / odometry sample (interpolated between)
    max_scan_skew_ns: int = 100 * MS  # scan is attached when this close, else left out (not a drop)
    max_ground_truth_skew_ns: int = 1 * MS
    require_depth: bool = True  # when the log has a depth stream, frames without a depth match are dropped
    require_odometry: bool = True  # when the log has an odometry stream, frames outside it are dropped
    interpolate: bool = True  # poses interpolated between bracketing samples (else the nearest sample)

    def __post_init__(self) -> None:
        for name in ("max_depth_skew_ns", "max_pose_skew_ns", "max_scan_skew_ns", "max_ground_truth_skew_ns"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise IngestError(f"sync policy: {name} must be a non-negative integer of nanoseconds, got {v!r}")

    def to_json(self) -> dict:
        return asdict(self)


# -- vectorized quaternion math ------------------------------------------------------------------
def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of (..., 3) arrays, the same products and differences (bit-identical), without its
    axis juggling, which costs far more than the arithmetic for the live path's one-row lookups."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b for (N, 7) poses (parent <- mid) @ (mid <- child)."""
    if a.shape == (1, 7) and b.shape == (1, 7) and a.dtype == b.dtype == np.float64:
        return np.array([_compose1(a[0].tolist(), b[0].tolist())], np.float64)
    return np.concatenate([a[..., :3] + qrot(a[..., 3:], b[..., :3]), qmul(a[..., 3:], b[..., 3:])], axis=-1)


def _compose1(a: list[float], b: list[float]) -> list[float]:
    """``compose`` of one pose pair in Python floats: the same operations in the same order, so the same
    bits (IEEE double arithmetic either way), without numpy's per-call cost, which is nearly all of a
    one-row lookup (the live frame assembly composes seven edges per frame)."""
    ux, uy, uz, w = a[3], a[4], a[5], a[6]
    vx, vy, vz = b[0], b[1], b[2]
    tx, ty, tz = 2.0 * (uy * vz - uz * vy), 2.0 * (uz * vx - ux * vz), 2.0 * (ux * vy - uy * vx)
    x = a[0] + (vx + w * tx + (uy * tz - uz * ty))
    y = a[1] + (vy + w * ty + (uz * tx - ux * tz))
    z = a[2] + (vz + w * tz + (ux * ty - uy * tx))
    bx, by, bz, bw = b[3], b[4], b[5], b[6]
    return [x, y, z,
            w * bx + ux * bw + uy * bz - uz * by,
            w * by - ux * bz + uy * bw + uz * bx,
            w * bz + ux * by - uy * bx + uz * bw,
            w * bw - ux * bx - uy * by - uz * bz]


def normalize_q(q: np.ndarray) -> np.ndarray:
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def slerp_v(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    q0, q1 = normalize_q(q0), normalize_q(q1)
    d = np.sum(q0 * q1, axis=-1)
    q1 = np.where((d < 0)[:, None], -q1, q1)
    d = np.abs(d)
    lin = d > 0.9995
    th = np.arccos(np.clip(d, -1.0, 1.0))
    s = np.sin(th)
    s = np.where(lin, 1.0, s)
    w0 = np.where(lin, 1.0 - t, np.sin((1.0 - t) * th) / s)
    w1 = np.where(lin, t, np.sin(t * th) / s)
    return normalize_q(w0[:, None] * q0 + w1[:, None] * q1)


def _normalize1(q: list[float]) -> list[float]:
    """``normalize_q`` of one quaternion in Python floats: the squares summed in numpy's order for a
    4-element row (left to right), the correctly rounded sqrt and divisions, so the same bits."""
    n = math.sqrt(((q[0] * q[0] + q[1] * q[1]) + q[2] * q[2]) + q[3] * q[3])
    return [q[0] / n, q[1] / n, q[2] / n, q[3] / n]


def _sample1(stamps: np.ndarray, poses: np.ndarray, t: int, interpolate: bool) -> tuple[np.ndarray, np.ndarray] | None:
    """``sample`` at one time in Python floats (the live frame assembly samples one time per edge, where
    numpy's per-call cost is nearly all of the work): the same operations in the same order, so the
    same bits; None where the slerp is not the near-linear case (trigonometry is left to numpy)."""
    n = len(stamps)
    i1 = min(max(int(stamps.searchsorted(t, side="left")), 0), n - 1)
    i0 = min(max(i1 - 1, 0), n - 1)
    t0, t1 = int(stamps[i0]), int(stamps[i1])
    skew = np.array([min(abs(t - t0), abs(t1 - t))], np.int64)
    if not interpolate or n == 1:
        near = i0 if abs(t - t0) <= abs(t1 - t) else i1
        return poses[[near]].copy(), skew
    span = float(t1 - t0)
    a = min(max((t - t0) / span if span > 0 else 0.0, 0.0), 1.0)
    p0, p1 = poses[i0].tolist(), poses[i1].tolist()
    q0, q1 = _normalize1(p0[3:]), _normalize1(p1[3:])
    d = ((q0[0] * q1[0] + q0[1] * q1[1]) + q0[2] * q1[2]) + q0[3] * q1[3]
    if d < 0:
        q1 = [-v for v in q1]
    if not abs(d) > 0.9995:
        return None
    w0, w1 = 1.0 - a, a
    q = _normalize1([w0 * q0[k] + w1 * q1[k] for k in range(4)])
    return np.array([[p0[k] + a * (p1[k] - p0[k]) for k in range(3)] + q], np.float64), skew


def sample(stamps: np.ndarray, poses: np.ndarray, t: np.ndarray, interpolate: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Poses at times ``t`` from sorted samples; returns (poses (N,7), skew_ns (N,)).

    Between two samples the pose is interpolated (lerp + slerp) and the skew is the distance to the
    nearer sample; outside the samples the nearest is held and the skew is the distance to it.
    """
    n = len(stamps)
    if len(t) == 1 and n and poses.dtype == np.float64 and stamps.dtype == t.dtype == np.int64:
        one = _sample1(stamps, poses, int(t[0]), interpolate)
        if one is not None:
            return one
    i1 = np.clip(np.searchsorted(stamps, t, side="left"), 0, n - 1)
    i0 = np.clip(i1 - 1, 0, n - 1)
    t0, t1 = stamps[i0], stamps[i1]
    skew = np.minimum(np.abs(t - t0), np.abs(t1 - t))
    if not interpolate or n == 1:
        near = np.where(np.abs(t - t0) <= np.abs(t1 - t), i0, i1)
        return poses[near].copy(), skew
    span = (t1 - t0).astype(np.float64)
    a = np.where(span > 0, (t - t0) / np.where(span > 0, span, 1.0), 0.0)
    a = np.clip(a, 0.0, 1.0)
    p0, p1 = poses[i0], poses[i1]
    xyz = p0[:, :3] + a[:, None] * (p1[:, :3] - p0[:, :3])
    q = slerp_v(p0[:, 3:], p1[:, 3:], a)
    return np.concatenate([xyz, q], axis=1), skew


class TfBuffer:
    """The TF tree of a whole log: per child frame one parent, static or a time series."""

    def __init__(self, child: list[str], parent: list[str], stamps: np.ndarray, poses: np.ndarray, static: np.ndarray) -> None:
        self.edges: dict[str, tuple[str, bool, np.ndarray, np.ndarray]] = {}
        self.conflicts: list[str] = []
        by_child: dict[str, list[int]] = {}
        for i, c in enumerate(child):
            by_child.setdefault(c, []).append(i)
        for c, idx in by_child.items():
            parents = Counter(parent[i] for i in idx)
            par, _ = parents.most_common(1)[0]
            if len(parents) > 1:
                self.conflicts.append(f"{c} has parents {sorted(parents)}; using {par}")
            idx = [i for i in idx if parent[i] == par]
            is_static = bool(all(static[i] for i in idx))
            if is_static:
                self.edges[c] = (par, True, np.zeros(1, np.int64), poses[[idx[-1]]])
            else:
                dyn = np.array([i for i in idx if not static[i]])
                st = stamps[dyn]
                order = np.argsort(st, kind="stable")
                st, ps = st[order], poses[dyn][order]
                keep = np.ones(len(st), bool)
                keep[1:] = st[1:] != st[:-1]  # duplicated stamps: the first sample wins
                self.edges[c] = (par, False, st[keep], ps[keep])

    @classmethod
    def from_edges(cls, edges: dict[str, tuple[str, bool, np.ndarray, np.ndarray]]) -> "TfBuffer":
        """A buffer of edges already in the constructor's form: per child (parent, static, stamps, poses),
        a static edge's one pose at stamp 0, a moving edge's stamps sorted and unique (the live frame
        assembler keeps its samples so, and skips the constructor's grouping and sorting)."""
        buf = cls.__new__(cls)
        buf.edges, buf.conflicts = dict(edges), []
        return buf

    def add_edge(self, parent: str, child: str, stamps: np.ndarray, poses: np.ndarray) -> bool:
        """Add a dynamic edge (odometry standing in for a missing odom -> base_link transform)."""
        if child in self.edges or len(stamps) == 0:
            return False
        order = np.argsort(stamps, kind="stable")
        self.edges[child] = (parent, False, stamps[order], poses[order])
        return True

    def chain(self, frame: str, root: str | None = None) -> list[str]:
        """Frames from ``frame`` up to ``root`` (or the tree's top)."""
        out = [frame]
        seen = {frame}
        while out[-1] in self.edges and out[-1] != root:
            par = self.edges[out[-1]][0]
            if par in seen:
                break
            out.append(par)
            seen.add(par)
        return out

    def root_of(self, frame: str) -> str:
        ch = self.chain(frame)
        return "map" if "map" in ch else ch[-1]

    def lookup(self, root: str, frame: str, t: np.ndarray, interpolate: bool = True) -> tuple[np.ndarray, np.ndarray] | None:
        """(root <- frame poses at t, largest skew along the chain) or None if not connected."""
        path = self.lookup_path(root, frame, t, interpolate)
        return None if path is None else path[frame]

    def lookup_path(self, root: str, frame: str, t: np.ndarray,
                    interpolate: bool = True) -> dict[str, tuple[np.ndarray, np.ndarray]] | None:
        """``lookup`` of ``frame`` and of every frame on its way up to ``root``, in one pass (each is
        the same as its own ``lookup``: composed from the root down); None if not connected."""
        ch = self.chain(frame, root)
        if ch[-1] != root:
            return None
        n = len(t)
        pose = np.tile(np.array([0, 0, 0, 0, 0, 0, 1.0]), (n, 1))
        skew = np.zeros(n, np.int64)
        out = {root: (pose, skew)}
        for c in reversed(ch[:-1]):  # compose from the root down: root <- ... <- frame
            par, is_static, st, ps = self.edges[c]
            if is_static:
                e = np.tile(ps[0], (n, 1))
            else:
                e, sk = sample(st, ps, t, interpolate)
                skew = np.maximum(skew, sk)
            pose = compose(pose, e)
            out[c] = (pose, skew)
        return out


def nearest(stamps: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the nearest stamp (stamps sorted) and the absolute skew."""
    n = len(stamps)
    i1 = np.clip(np.searchsorted(stamps, t), 0, n - 1)
    i0 = np.clip(i1 - 1, 0, n - 1)
    d0, d1 = np.abs(t - stamps[i0]), np.abs(stamps[i1] - t)
    return np.where(d0 <= d1, i0, i1), np.minimum(d0, d1)
