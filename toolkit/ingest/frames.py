"""Build frames.parquet, the synchronized perception-frame index, from the written small tables."""

from __future__ import annotations

from collections import Counter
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


def build_frames(root: Path, policy: SyncPolicy, clock_shift_ns: int | None) -> tuple[pa.Table, dict]:
    """Write nothing; return the frames table and the sync report for info.json."""
    dropped: Counter[str] = Counter()
    report: dict = {"policy": policy.to_json(), "clock": "header", "dropped": dropped, "notes": []}
    rgb = _read(root, "rgb", ["log_time_ns", "header_stamp_ns", "frame_id"])
    empty = FRAMES_SCHEMA.empty_table()
    if rgb is None or rgb.num_rows == 0:
        report.update(frames=0, rgb_messages=0)
        report["notes"].append("no RGB frames: the frame index is empty")
        return empty, _finish(report)
    t_all = _stamps(rgb, clock_shift_ns)
    log_all = rgb.column("log_time_ns").to_numpy()
    fid_all = np.array(rgb.column("frame_id").to_pylist(), dtype=object)
    order = np.argsort(t_all, kind="stable")
    keep = np.ones(len(order), bool)
    keep[1:] = t_all[order][1:] != t_all[order][:-1]
    dropped["duplicate_stamp"] += int((~keep).sum())
    rows = order[keep]
    t = t_all[rows]
    n0 = len(rows)
    ok = np.ones(len(rows), bool)

    # depth partner
    depth = _read(root, "depth", ["log_time_ns", "header_stamp_ns"])
    depth_row = np.full(len(rows), -1, np.int64)
    depth_skew = np.zeros(len(rows), np.int64)
    if depth is not None and depth.num_rows:
        ds = _stamps(depth, clock_shift_ns)
        dord = np.argsort(ds, kind="stable")
        idx, sk = nearest(ds[dord], t)
        depth_row, depth_skew = dord[idx], sk
        bad = ok & (sk > policy.max_depth_skew_ns)
        if policy.require_depth:
            dropped["depth_skew"] += int(bad.sum())
            ok &= ~bad
    elif depth is not None and policy.require_depth:
        dropped["no_depth"] += int(ok.sum())
        ok[:] = False

    # odometry
    odom = _read(root, "odometry", ["log_time_ns", "header_stamp_ns", "frame_id", "child_frame_id", "pose"])
    odom_pose = None
    odom_skew = None
    base_frame = "base_link"
    if odom is not None and odom.num_rows:
        os_ = _stamps(odom, clock_shift_ns)
        oo = np.argsort(os_, kind="stable")
        poses = np.asarray(odom.column("pose").to_pylist(), dtype=np.float64)[oo]
        ost = os_[oo]
        k = np.ones(len(ost), bool)
        k[1:] = ost[1:] != ost[:-1]
        ost, poses = ost[k], poses[k]
        odom_pose, odom_skew = sample(ost, poses, t, policy.interpolate)
        base_frame = Counter(odom.column("child_frame_id").to_pylist()).most_common(1)[0][0] or "base_link"
        odom_frame = Counter(odom.column("frame_id").to_pylist()).most_common(1)[0][0] or "odom"
        bad = ok & (odom_skew > policy.max_pose_skew_ns)
        if policy.require_odometry:
            dropped["odom_skew"] += int(bad.sum())
            ok &= ~bad
    else:
        odom_frame = "odom"

    # TF tree: camera pose and base pose at the RGB stamps
    tf = _read(root, "tf", ["log_time_ns", "header_stamp_ns", "frame_id", "child_frame_id", "transform", "is_static"])
    if tf is not None and tf.num_rows:
        tf_st = _stamps(tf, clock_shift_ns)
        buf = TfBuffer(tf.column("child_frame_id").to_pylist(), tf.column("frame_id").to_pylist(), tf_st,
                       np.asarray(tf.column("transform").to_pylist(), dtype=np.float64),
                       np.asarray(tf.column("is_static").to_pylist(), dtype=bool))
        report["notes"].extend(buf.conflicts)
    else:
        buf = TfBuffer([], [], np.zeros(0, np.int64), np.zeros((0, 7)), np.zeros(0, bool))
    if odom is not None and odom.num_rows and buf.add_edge(odom_frame, base_frame, ost, poses):
        report["notes"].append(f"TF has no {odom_frame} -> {base_frame}; the odometry topic stands in for it")

    cam_pose = np.zeros((len(rows), 7))
    base_pose = np.full((len(rows), 7), np.nan)
    tf_skew = np.zeros(len(rows), np.int64)
    pose_frame = np.empty(len(rows), dtype=object)
    cam_frames = fid_all[rows]
    for cf in sorted(set(cam_frames)):
        sel = cam_frames == cf
        root_frame = buf.root_of(cf)
        got = buf.lookup(root_frame, cf, t[sel], policy.interpolate) if root_frame != cf else None
        if got is None:
            dropped["no_tf_chain"] += int((ok & sel).sum())
            ok &= ~sel
            report["notes"].append(f"no TF chain from {cf!r} to a root frame (map or odom): its frames are dropped")
            continue
        cam_pose[sel], tf_skew[sel] = got
        pose_frame[sel] = root_frame
        b = buf.lookup(root_frame, base_frame, t[sel], policy.interpolate)
        if b is not None:
            base_pose[sel] = b[0]
    bad = ok & (tf_skew > policy.max_pose_skew_ns)
    dropped["tf_skew"] += int(bad.sum())
    ok &= ~bad

    # optional partners: scan and ground truth
    scan_row = np.full(len(rows), -1, np.int64)
    scan_skew = np.full(len(rows), -1, np.int64)
    scan = _read(root, "scan", ["log_time_ns", "header_stamp_ns"])
    if scan is not None and scan.num_rows:
        ss = _stamps(scan, clock_shift_ns)
        so = np.argsort(ss, kind="stable")
        idx, sk = nearest(ss[so], t)
        near = sk <= policy.max_scan_skew_ns
        scan_row = np.where(near, so[idx], -1)
        scan_skew = np.where(near, sk, -1)
        report["scan_unmatched"] = int((ok & ~near).sum())
    gt_row = np.full(len(rows), -1, np.int64)
    gt = _read(root, "ground_truth", ["log_time_ns", "header_stamp_ns"])
    if gt is not None and gt.num_rows:
        gs = _stamps(gt, clock_shift_ns)
        go = np.argsort(gs, kind="stable")
        idx, sk = nearest(gs[go], t)
        gt_row = np.where(sk <= policy.max_ground_truth_skew_ns, go[idx], -1)
        report["ground_truth_unmatched"] = int((ok & (gt_row < 0)).sum())

    k = np.nonzero(ok)[0]
    n = len(k)
    has_base = ~np.isnan(base_pose[k, 0])
    table = pa.Table.from_arrays(
        [
            pa.array(np.arange(n, dtype=np.int64)),
            pa.array(t[k]),
            pa.array(log_all[rows][k].astype(np.int64)),
            pa.array(rows[k].astype(np.int64)),
            pa.array(depth_row[k].astype(np.int64)),
            pa.array(depth_skew[k].astype(np.int64)),
            pa.array(pose_frame[k].tolist(), pa.string()),
            pa.array(cam_frames[k].tolist(), pa.string()),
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
        rgb_messages=int(len(t_all)),
        candidates=n0,
        skew={
            "depth": _stats(depth_skew[k]) if depth is not None else None,
            "tf": _stats(tf_skew[k]),
            "odometry": _stats(odom_skew[k]) if odom_skew is not None else None,
            "scan": _stats(scan_skew[k][scan_skew[k] >= 0]) if scan is not None else None,
        },
        base_frame=base_frame,
    )
    report["static_tf"] = {"base_link": _static_from(buf, base_frame)}
    return table, _finish(report)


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
