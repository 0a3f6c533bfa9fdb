"""From 2D detections to 3D observations in the map frame, with the aligned depth image (Open3D).

For each detection: crop the depth inside the box (inset 10 % so the background at the box border
stays out), back-project the pixels into the camera frame and then the map frame, drop the floor,
remove a horizontal support plane under the object (a table top, the floor of the box a ball sits
in) with RANSAC, and split what is left with DBSCAN. The cluster that fills the middle of the box
is the object. Its visible surface is only the near side, so the centre is pushed back along the
viewing direction by at least half the class's smallest footprint size, and put half its height
under the top (or above the bottom when the box is cut at the image's top edge). The covariance is
narrow across the line of sight and wide along it, and grows with range.

With a ``verify`` (the bank's depth check, verify.py) the detections it rejects are dropped first. With a
``size_evidence`` (the bank's, from its calibrations), each detection's box width at the
object's depth is also checked against its class's width (``log_width_ratio``; calibrate.SizeModel):
the detection's ``p_true`` and ``evidence`` carry that log-likelihood ratio too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Sequence

import numpy as np

from ..classes import BY_NAME, SUPPORTS
from ..errors import PerceptionError
from ..messages import CameraIntrinsics, Detection, Frame, Observation3D
from .calibrate import logit, sigmoid
from .detector import BORDER_PX  # a box this close to the image edge is cut: its width says nothing


def middle_depths(box, depth: np.ndarray) -> np.ndarray:
    """The depths (float64, metres, returns only) in the middle half of ``box``: the object, not what is
    around or behind it."""
    x0, y0, x1, y1 = box
    h, w = depth.shape
    qx, qy = (x1 - x0) / 4, (y1 - y0) / 4
    u0, u1 = int(x0 + qx), max(int(math.ceil(x1 - qx)), int(x0 + qx) + 1)
    v0, v1 = int(y0 + qy), max(int(math.ceil(y1 - qy)), int(y0 + qy) + 1)
    z = np.asarray(depth[max(v0, 0):min(v1, h), max(u0, 0):min(u1, w)], dtype=np.float64).ravel()
    return z[z > 0]


def log_width_ratio(det: Detection, depth: np.ndarray, k, median: float | None = None) -> float | None:
    """log(box width in metres at the object's depth / the class's nominal width), or None where it
    cannot be told: the box is cut by the left or right image border, or cut by the top or bottom one
    to less than half its width in height (a round object's widest part may be out of view), the class
    is unknown, or the middle half of the box has no depth. The object's depth is the median over the
    middle half of the box (the object, not what is around or behind it); ``median`` is that median when
    the caller has it already."""
    cls = BY_NAME.get(det.class_name)
    x0, y0, x1, y1 = det.box
    h, w = depth.shape
    if cls is None or x1 <= x0 or x0 <= BORDER_PX or x1 >= w - BORDER_PX:
        return None
    if (y0 <= BORDER_PX or y1 >= h - BORDER_PX) and (y1 - y0) < 0.5 * (x1 - x0):
        return None
    if median is None:
        z = middle_depths(det.box, depth)
        if not len(z):
            return None
        median = float(np.median(z))
    width_m = (x1 - x0) * median / k.fx
    return math.log(max(width_m, 1e-3) / min(cls.size[0], cls.size[1]))


RANSAC_ITERATIONS = 60


def support_plane(pts: np.ndarray, threshold: float, iterations: int = RANSAC_ITERATIONS, seed: int = 0):
    """RANSAC plane (a, b, c, d, inlier indices) with a x + b y + c z + d = 0, refitted to its inliers.

    Seeded per call, so the lift is a function of its input alone (Open3D's segment_plane draws from
    one process-wide generator: the same detection lifted twice could differ)."""
    rng = np.random.default_rng(seed)
    tri = pts[rng.integers(0, len(pts), (iterations, 3))]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1)
    ok = norm > 1e-12
    if not ok.any():
        return 0.0, 0.0, 1.0, 0.0, np.zeros(0, int)
    n = n[ok] / norm[ok, None]
    d = -np.einsum("ij,ij->i", n, tri[ok, 0])
    counts = (np.abs(pts @ n.T + d) <= threshold).sum(0)
    k = int(np.argmax(counts))  # first best: ties go to the earliest sample, deterministically
    n_k, d_k = n[k], float(d[k])
    inl = np.nonzero(np.abs(pts @ n_k + d_k) <= threshold)[0]
    if len(inl) >= 3:  # least squares through the inliers, as Open3D does, kept if it holds as many
        centre = pts[inl].mean(0)
        normal = np.linalg.svd(pts[inl] - centre, full_matrices=False)[2][-1]
        refit = np.nonzero(np.abs((pts - centre) @ normal) <= threshold)[0]
        if len(refit) >= len(inl):
            n_k, d_k, inl = normal, -float(normal @ centre), refit
    return float(n_k[0]), float(n_k[1]), float(n_k[2]), d_k, inl


@dataclass(frozen=True)
class LiftParams:
    inset: float = 0.1  # fraction of the box width / height trimmed on each side
    max_points: int = 900  # depth pixels sampled per detection
    min_points: int = 6
    floor_margin: float = 0.02  # metres above the floor plane that count as floor
    sigma_lateral: tuple[float, float] = (0.01, 0.01)  # a + b * range, metres
    sigma_along: tuple[float, float] = (0.02, 0.02)
    sigma_vertical: tuple[float, float] = (0.01, 0.01)


class Lifter:
    def __init__(self, max_range: float = 4.5, params: LiftParams = LiftParams(),
                 size_evidence: Callable[[Detection, float], float] | None = None,
                 verify: Callable[[Sequence[Detection], np.ndarray, CameraIntrinsics, np.ndarray], list[Detection]]
                 | None = None) -> None:
        if max_range <= 0:
            raise PerceptionError(f"Lifter: max_range must be positive, got {max_range}")
        self.max_range = float(max_range)
        self.params = params
        self.size_evidence = size_evidence  # (detection, log width ratio) -> log-likelihood ratio
        self.verify = verify  # (detections, depth, intrinsics, map <- camera) -> those kept (the bank's depth check)

    def lift(self, frame: Frame, detections: Sequence[Detection]) -> list[Observation3D]:
        """Observations for the detections that have enough depth inside ``max_range`` (others dropped)."""
        if not detections:
            return []
        depth = np.asarray(frame.depth)
        k = frame.intrinsics
        if depth.ndim != 2 or depth.shape != (k.height, k.width):
            raise PerceptionError(
                f"Lifter: depth image shape {depth.shape} does not match the intrinsics {k.width}x{k.height}"
            )
        rot = frame.camera_pose.matrix()
        cam = np.asarray(frame.camera_pose.translation, float)
        floor_z = float(frame.base_pose.translation[2])
        out = []
        if self.verify is not None:
            detections = self.verify(detections, depth, k, rot)
        for det in detections:
            if self.size_evidence is not None and det.p_true is not None:
                det = self._with_size(det, depth, k)
            obs = self._lift_one(det, depth, k, rot, cam, floor_z, frame.stamp_ns)
            if obs is not None:
                out.append(obs)
        return out

    # ------------------------------------------------------------------------------------------

    def _with_size(self, det: Detection, depth: np.ndarray, k) -> Detection:
        r = log_width_ratio(det, depth, k)
        e = self.size_evidence(det, r) if r is not None else 0.0
        if not e:
            return det
        return replace(det, p_true=sigmoid(logit(det.p_true) + e), evidence=(det.evidence or 0.0) + e)

    def _points(self, det: Detection, depth: np.ndarray, k, rot: np.ndarray, cam: np.ndarray):
        p = self.params
        h, w = depth.shape
        x0, y0, x1, y1 = det.box
        bw, bh = x1 - x0, y1 - y0
        u0 = int(np.clip(math.floor(x0 + p.inset * bw), 0, w - 1))
        u1 = int(np.clip(math.ceil(x1 - p.inset * bw), u0 + 1, w))
        v0 = int(np.clip(math.floor(y0 + p.inset * bh), 0, h - 1))
        v1 = int(np.clip(math.ceil(y1 - p.inset * bh), v0 + 1, h))
        area = (u1 - u0) * (v1 - v0)
        step = max(1, int(math.ceil(math.sqrt(area / p.max_points))))
        vs, us = np.mgrid[v0:v1:step, u0:u1:step]
        z = depth[vs, us]
        ok = (z > 0) & (z <= self.max_range + 1.0)
        if ok.sum() < p.min_points:
            return None
        z, us, vs = z[ok].astype(np.float64), us[ok], vs[ok]
        xc = (us + 0.5 - k.cx) * z / k.fx
        yc = (vs + 0.5 - k.cy) * z / k.fy
        pts_cam = np.stack([xc, yc, z], 1)
        pts = pts_cam @ rot[:3, :3].T + rot[:3, 3]
        # Which samples lie in the middle half of the box: the object, not its surroundings.
        cu, cv = (x0 + x1) / 2, (y0 + y1) / 2
        central = (np.abs(us + 0.5 - cu) <= bw / 4 + 0.5) & (np.abs(vs + 0.5 - cv) <= bh / 4 + 0.5)
        return pts, central, float(np.median(z)), step

    def _lift_one(self, det, depth, k, rot, cam, floor_z, stamp_ns) -> Observation3D | None:
        import open3d as o3d

        p = self.params
        got = self._points(det, depth, k, rot, cam)
        if got is None:
            return None
        pts, central, med_z, step = got
        keep = pts[:, 2] > floor_z + p.floor_margin
        pts, central = pts[keep], central[keep]
        if len(pts) < p.min_points:
            return None
        cls = BY_NAME.get(det.class_name)
        spacing = med_z * step / k.fx  # metres between neighbouring samples at the object's range
        noise = 0.001 + 0.002 * med_z * med_z
        pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
        if det.class_name not in SUPPORTS and len(pts) >= 30:
            # A horizontal plane under most of the points is what the object stands on: remove it.
            thr = max(0.008, 2.5 * noise)
            a, b, c, d, inl = support_plane(pts, thr)
            if len(inl) >= 0.25 * len(pts) and abs(c) > 0.95:
                plane_z = -d / c
                rest = np.ones(len(pts), bool)
                rest[inl] = False
                if rest.sum() >= p.min_points and np.percentile(pts[rest, 2], 20) > plane_z + thr:
                    pts, central = pts[rest], central[rest]
                    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
        eps = max(0.03, 2.5 * spacing, 4.0 * noise)
        labels = np.asarray(pcd.cluster_dbscan(eps, min(4, p.min_points), False))
        best, best_score = None, -1.0
        cam_xy = cam[:2]
        for lab in np.unique(labels):
            if lab < 0:
                continue
            m = labels == lab
            if m.sum() < 3:
                continue
            score = float(central[m].sum()) + 0.25 * float(m.sum())
            # Among equals, the nearer cluster occludes the others: it is the object.
            near = float(np.median(np.linalg.norm(pts[m, :2] - cam_xy, axis=1)))
            if score > best_score + 1e-9 or (abs(score - best_score) <= 1e-9 and near < best[1]):
                best, best_score = (m, near), score
        if best is None:
            return None
        obj = pts[best[0]]
        if len(obj) < min(p.min_points, 4):
            return None
        return self._observation(det, obj, cls, cam, stamp_ns, depth.shape)

    def _observation(self, det, obj, cls, cam, stamp_ns, shape) -> Observation3D | None:
        p = self.params
        rel = obj[:, :2] - cam[:2]
        mean_dir = rel.mean(0)
        n = np.linalg.norm(mean_dir)
        u = mean_dir / n if n > 1e-9 else np.array([1.0, 0.0])
        perp = np.array([-u[1], u[0]])
        s = rel @ u
        t = rel @ perp
        # one percentile call per array (each quantile is computed as a call of its own computes it)
        (s_near, t_lo), (s_far, t_hi) = np.percentile(np.stack([s, t]), [5, 95], axis=1)
        z_lo, z_hi = np.percentile(obj[:, 2], [3, 97])
        if cls is not None and not cls.resizable:
            depth_prior = min(cls.size[0], cls.size[1])
            height = cls.size[2]
        else:
            depth_prior, height = 0.0, None
        s_c = max((s_near + s_far) / 2, s_near + depth_prior / 2)
        t_c = (t_lo + t_hi) / 2
        h_img = shape[0]
        if height is None:
            z_c = (z_lo + z_hi) / 2
        elif det.box[1] <= 1.0 and det.box[3] < h_img - 1:  # top cut off by the image edge
            z_c = z_lo + height / 2
        else:
            z_c = z_hi - height / 2
        xy = cam[:2] + s_c * u + t_c * perp
        centroid = np.array([xy[0], xy[1], z_c])
        rng_m = float(np.linalg.norm(centroid - cam))
        if rng_m > self.max_range:
            return None
        # Extent: the visible points mirrored through the centre (the far side is not seen).
        half = np.maximum(np.percentile(np.abs(obj - centroid), 95, axis=0), 0.01)
        extent = 2 * half
        sl = p.sigma_lateral[0] + p.sigma_lateral[1] * rng_m
        sa = p.sigma_along[0] + p.sigma_along[1] * rng_m + 0.15 * depth_prior
        sv = p.sigma_vertical[0] + p.sigma_vertical[1] * rng_m
        x0, y0, x1, y1 = det.box
        if x0 <= 1.0 or y0 <= 1.0 or x1 >= shape[1] - 1 or y1 >= shape[0] - 1:
            # Cut by the image edge: part of the object is out of view, so its centre is less certain.
            big = 0.5 * max(cls.size) if cls is not None else 0.3
            sl, sa, sv = sl + big, sa + big, sv + 0.5 * big
        r = np.array([[u[0], perp[0], 0.0], [u[1], perp[1], 0.0], [0.0, 0.0, 1.0]])
        cov = r @ np.diag([sa * sa, sl * sl, sv * sv]) @ r.T
        return Observation3D(det.class_name, float(det.score), centroid, extent, cov, int(stamp_ns), rng_m,
                             cam.copy(), det, int(len(obj)))
