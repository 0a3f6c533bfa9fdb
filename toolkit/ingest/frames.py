"""Build frames.parquet, the synchronized perception-frame index, from the written small tables."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..dataset.format import FRAMES_SCHEMA, stream_path
from .sync import SyncPolicy, TfBuffer, nearest, sample


def _read(root: Path, stream: str, columns: list[str]) -> pa.Table | None:
    p = root / stream_path(stream)
    return pq.read_table(p, columns=columns) if p.is_file() else None


def _stamps(t: pa.Table, shift_ns: int | None) -> np.ndarray:
    """Header stamps, or log time moved into the header clock when a stream's header stamps are all zero."""
    h = t.column("header_stamp_ns").to_numpy().astype(np.int64)
    if len(h) and not h.any():
        return t.column("log_time_ns").to_numpy().astype(np.int64) - int(shift_ns or 0)
    return h


def _stats(skew: np.ndarray) -> dict:
    if len(skew) == 0:
        return {"mean_ns": None, "p50_ns": None, "max_ns": None}
    return {"mean_ns": int(np.mean(skew)), "p50_ns": int(np.median(skew)), "max_ns": int(np.max(skew))}


@dataclass
class _Candidates:
    """The RGB frames being synchronized: their rows and stamps, which are still kept, and why others went."""

    rows: np.ndarray  # row in rgb.parquet of each candidate (stamp order, duplicates removed)
    t: np.ndarray  # header stamps (the sync clock)
    log: np.ndarray  # log times of the candidates
    frame_ids: np.ndarray
    ok: np.ndarray
    dropped: Counter
    report: dict

    def drop(self, reason: str, bad: np.ndarray) -> None:
        self.dropped[reason] += int((self.ok & bad).sum())
        self.ok &= ~bad


def build_frames(root: Path, policy: SyncPolicy, clock_shift_ns: int | None) -> tuple[pa.Table, dict]:
    """Write nothing; return the frames table and the sync report for info.json.

    Steps: the RGB candidates (stamp order, duplicates dropped), their depth partner, odometry, the
    TF tree and the camera/base poses from it, the optional scan and ground-truth partners, the table."""
    dropped: Counter[str] = Counter()
    report: dict = {"policy": policy.to_json(), "clock": "header", "dropped": dropped, "notes": []}
    rgb = _read(root, "rgb", ["log_time_ns", "header_stamp_ns", "frame_id"])
    if rgb is None or rgb.num_rows == 0:
        report.update(frames=0, rgb_messages=0)
        report["notes"].append("no RGB frames: the frame index is empty")
        return FRAMES_SCHEMA.empty_table(), _finish(report)
    c = _rgb_candidates(rgb, clock_shift_ns, dropped, report)
    depth_row, depth_skew, has_depth = _depth_partner(root, c, policy, clock_shift_ns)
    odom = _odometry(root, c, policy, clock_shift_ns)
    buf = _tf_buffer(root, c, odom, clock_shift_ns)
    cam_pose, base_pose, tf_skew, pose_frame = _poses(c, buf, odom["base_frame"], policy)
    scan_row, scan_skew, has_scan = _scan_partner(root, c, policy, clock_shift_ns)
    gt_row = _ground_truth_partner(root, c, policy, clock_shift_ns)

    k = np.nonzero(c.ok)[0]
    n = len(k)
    has_base = ~np.isnan(base_pose[k, 0])
    odom_pose, odom_skew = odom["pose"], odom["skew"]
    table = pa.Table.from_arrays(
        [
            pa.array(np.arange(n, dtype=np.int64)),
            pa.array(c.t[k]),
            pa.array(c.log[k].astype(np.int64)),
            pa.array(c.rows[k].astype(np.int64)),
            pa.array(depth_row[k].astype(np.int64)),
            pa.array(depth_skew[k].astype(np.int64)),
            pa.array(pose_frame[k].tolist(), pa.string()),
            pa.array(c.frame_ids[k].tolist(), pa.string()),
            pa.array(cam_pose[k].tolist(), FRAMES_SCHEMA.field("camera_pose").type),
            pa.array([p if h else None for p, h in zip(base_pose[k].tolist(), has_base)], FRAMES_SCHEMA.field("base_pose").type),
            pa.array(tf_skew[k].astype(np.int64)),
            pa.array(odom_pose[k].tolist() if odom_pose is not None else [None] * n, FRAMES_SCHEMA.field("odom_pose").type),
            pa.array(odom_skew[k].astype(np.int64) if odom_skew is not None else [None] * n, pa.int64()),
            pa.array(scan_row[k]),
            pa.array([None if s < 0 else int(s) for s in scan_skew[k]], pa.int64()),
            pa.array(gt_row[k]),
        ],
        schema=FRAMES_SCHEMA,
    )
    report.update(
        frames=n,
        rgb_messages=int(rgb.num_rows),
        candidates=len(c.rows),
        skew={
            "depth": _stats(depth_skew[k]) if has_depth else None,
            "tf": _stats(tf_skew[k]),
            "odometry": _stats(odom_skew[k]) if odom_skew is not None else None,
            "scan": _stats(scan_skew[k][scan_skew[k] >= 0]) if has_scan else None,
        },
        base_frame=odom["base_frame"],
    )
    report["static_tf"] = {"base_link": _static_from(buf, odom["base_frame"])}
    return table, _finish(report)


def _rgb_candidates(rgb: pa.Table, shift: int | None, dropped: Counter, report: dict) -> _Candidates:
    t_all = _stamps(rgb, shift)
    log_all = rgb.column("log_time_ns").to_numpy()
    fid_all = np.array(rgb.column("frame_id").to_pylist(), dtype=object)
    order = np.argsort(t_all, kind="stable")
    keep = np.ones(len(order), bool)
    keep[1:] = t_all[order][1:] != t_all[order][:-1]
    dropped["duplicate_stamp"] += int((~keep).sum())
    rows = order[keep]
    return _Candidates(rows, t_all[rows], log_all[rows], fid_all[rows], np.ones(len(rows), bool), dropped, report)


def _depth_partner(root: Path, c: _Candidates, policy: SyncPolicy, shift: int | None):
    """(depth row, skew, the log has depth) per candidate; too far a partner drops the frame when required."""
    depth = _read(root, "depth", ["log_time_ns", "header_stamp_ns"])
    depth_row = np.full(len(c.rows), -1, np.int64)
    depth_skew = np.zeros(len(c.rows), np.int64)
    if depth is not None and depth.num_rows:
        ds = _stamps(depth, shift)
        dord = np.argsort(ds, kind="stable")
        idx, sk = nearest(ds[dord], c.t)
        depth_row, depth_skew = dord[idx], sk
        if policy.require_depth:
            c.drop("depth_skew", sk > policy.max_depth_skew_ns)
    elif depth is not None and policy.require_depth:
        c.drop("no_depth", np.ones(len(c.rows), bool))
    return depth_row, depth_skew, depth is not None


def _odometry(root: Path, c: _Candidates, policy: SyncPolicy, shift: int | None) -> dict:
    """Odometry poses sampled at the candidates' stamps (dropping those too far from a sample when
    required), and the odometry's frames (the base frame names the robot in the TF tree)."""
    odom = _read(root, "odometry", ["log_time_ns", "header_stamp_ns", "frame_id", "child_frame_id", "pose"])
    out = {"pose": None, "skew": None, "base_frame": "base_link", "frame": "odom", "stamps": None, "poses": None}
    if odom is None or not odom.num_rows:
        return out
    os_ = _stamps(odom, shift)
    oo = np.argsort(os_, kind="stable")
    poses = np.asarray(odom.column("pose").to_pylist(), dtype=np.float64)[oo]
    ost = os_[oo]
    k = np.ones(len(ost), bool)
    k[1:] = ost[1:] != ost[:-1]
    ost, poses = ost[k], poses[k]
    out["pose"], out["skew"] = sample(ost, poses, c.t, policy.interpolate)
    out["base_frame"] = Counter(odom.column("child_frame_id").to_pylist()).most_common(1)[0][0] or "base_link"
    out["frame"] = Counter(odom.column("frame_id").to_pylist()).most_common(1)[0][0] or "odom"
    out["stamps"], out["poses"] = ost, poses
    if policy.require_odometry:
        c.drop("odom_skew", out["skew"] > policy.max_pose_skew_ns)
    return out


def _tf_buffer(root: Path, c: _Candidates, odom: dict, shift: int | None) -> TfBuffer:
    """The log's TF tree; the odometry topic stands in for a missing odom -> base edge."""
    tf = _read(root, "tf", ["log_time_ns", "header_stamp_ns", "frame_id", "child_frame_id", "transform", "is_static"])
    if tf is not None and tf.num_rows:
        buf = TfBuffer(tf.column("child_frame_id").to_pylist(), tf.column("frame_id").to_pylist(), _stamps(tf, shift),
                       np.asarray(tf.column("transform").to_pylist(), dtype=np.float64),
                       np.asarray(tf.column("is_static").to_pylist(), dtype=bool))
        c.report["notes"].extend(buf.conflicts)
    else:
        buf = TfBuffer([], [], np.zeros(0, np.int64), np.zeros((0, 7)), np.zeros(0, bool))
    if odom["stamps"] is not None and buf.add_edge(odom["frame"], odom["base_frame"], odom["stamps"], odom["poses"]):
        c.report["notes"].append(f"TF has no {odom['frame']} -> {odom['base_frame']}; the odometry topic stands in for it")
    return buf


def _poses(c: _Candidates, buf: TfBuffer, base_frame: str, policy: SyncPolicy):
    """Camera and base poses at the candidates' stamps from the TF tree, per camera frame; frames
    without a chain to a root, or too far from a TF sample, are dropped."""
    n = len(c.rows)
    cam_pose = np.zeros((n, 7))
    base_pose = np.full((n, 7), np.nan)
    tf_skew = np.zeros(n, np.int64)
    pose_frame = np.empty(n, dtype=object)
    for cf in sorted(set(c.frame_ids)):
        sel = c.frame_ids == cf
        root_frame = buf.root_of(cf)
        got = buf.lookup(root_frame, cf, c.t[sel], policy.interpolate) if root_frame != cf else None
        if got is None:
            c.drop("no_tf_chain", sel)
            c.report["notes"].append(f"no TF chain from {cf!r} to a root frame (map or odom): its frames are dropped")
            continue
        cam_pose[sel], tf_skew[sel] = got
        pose_frame[sel] = root_frame
        b = buf.lookup(root_frame, base_frame, c.t[sel], policy.interpolate)
        if b is not None:
            base_pose[sel] = b[0]
    c.drop("tf_skew", tf_skew > policy.max_pose_skew_ns)
    return cam_pose, base_pose, tf_skew, pose_frame


def _scan_partner(root: Path, c: _Candidates, policy: SyncPolicy, shift: int | None):
    """The nearest scan within tolerance (else -1): attached when close, never a reason to drop."""
    n = len(c.rows)
    scan_row = np.full(n, -1, np.int64)
    scan_skew = np.full(n, -1, np.int64)
    scan = _read(root, "scan", ["log_time_ns", "header_stamp_ns"])
    if scan is not None and scan.num_rows:
        ss = _stamps(scan, shift)
        so = np.argsort(ss, kind="stable")
        idx, sk = nearest(ss[so], c.t)
        near = sk <= policy.max_scan_skew_ns
        scan_row = np.where(near, so[idx], -1)
        scan_skew = np.where(near, sk, -1)
        c.report["scan_unmatched"] = int((c.ok & ~near).sum())
    return scan_row, scan_skew, scan is not None


def _ground_truth_partner(root: Path, c: _Candidates, policy: SyncPolicy, shift: int | None) -> np.ndarray:
    gt_row = np.full(len(c.rows), -1, np.int64)
    gt = _read(root, "ground_truth", ["log_time_ns", "header_stamp_ns"])
    if gt is not None and gt.num_rows:
        gs = _stamps(gt, shift)
        go = np.argsort(gs, kind="stable")
        idx, sk = nearest(gs[go], c.t)
        gt_row = np.where(sk <= policy.max_ground_truth_skew_ns, go[idx], -1)
        c.report["ground_truth_unmatched"] = int((c.ok & (gt_row < 0)).sum())
    return gt_row


def _static_from(buf: TfBuffer, base: str) -> dict:
    """base <- frame for every frame hanging below ``base`` through static transforms only (laser, camera)."""
    out = {}
    for child, (par, is_static, _st, _ps) in buf.edges.items():
        ch = buf.chain(child, base)
        if ch[-1] != base or child == base:
            continue
        if all(buf.edges[c][1] for c in ch[:-1]):
            got = buf.lookup(base, child, np.zeros(1, np.int64))
            if got is not None:
                out[child] = [float(v) for v in got[0][0]]
    return out


def _finish(report: dict) -> dict:
    report["dropped"] = {k: int(v) for k, v in sorted(report["dropped"].items()) if v}
    return report
