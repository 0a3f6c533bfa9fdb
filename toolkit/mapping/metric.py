"""The metric layer of a particle: a GTSAM iSAM2 graph of Pose2 robot poses and Point2 landmarks,
plus the seen objects' semantics (class Dirichlet, height, extent, counts).

Particles whose association histories are identical hold the *same* layer object; a layer is copied
with ``gtsam.ISAM2(other)`` only when its holders diverge (copy on write). That keeps the number of
iSAM2 updates per frame at the number of distinct histories, not the number of particles, and is exact.

With ``MapConfig.pose_window`` > 0 (the live node's setting) a layer keeps at most that many pose nodes:
the older half is marginalized out into one linear prior on what it touched (the oldest kept pose and the
landmarks it saw: GTSAM's partial elimination, held as a ``LinearContainerFactor``) and the iSAM2 is rebuilt
from the rest, so memory and the per-update cost stay bounded over a long run. Landmarks are never dropped.
The default 0 keeps every pose (offline replay and the closed loop).

Heights are filtered outside the graph: with planar robot poses a landmark's z does not depend on any
pose variable, so the 3D problem splits exactly into the 2D pose/landmark graph plus a scalar Kalman
filter per landmark (the xy-z correlation of one observation is dropped; see docs/mapping.md).
"""

from __future__ import annotations

import math

import gtsam
import numpy as np
from gtsam.symbol_shorthand import L, X

from ..classes import BY_NAME, CLASS_NAMES
from ..perception.calibrate import logit
from .config import MapConfig
from .geometry import bearing_range, between, compose
from .keys import Assoc

NUM_CLASSES = len(CLASS_NAMES)
CLASS_SIZES = np.array([BY_NAME[c].size for c in CLASS_NAMES], dtype=float)


def detection_confidence(o) -> tuple[float, float]:
    """(P(real), evidence) of an observation: its detector's calibration, else the score read as P."""
    d = o.detection
    p = d.p_true if d is not None and d.p_true is not None else min(max(float(o.score), 0.0), 1.0)
    ev = d.evidence if d is not None and d.evidence is not None else logit(p)
    return float(p), float(ev)


class FrameObservations:
    """One frame's observations prepared once for every particle: base-frame points and covariances."""

    def __init__(self, stamp_ns: int, believed: np.ndarray, odom: np.ndarray, obs: list, *, past: bool = False,
                 sigma_floor: float = 0.0, size_fraction: float = 0.0) -> None:
        from .geometry import rotate_covs

        self.stamp_ns = int(stamp_ns)
        self.believed = believed  # (x, y, yaw) map <- base_link the lifter used
        self.odom = odom  # (x, y, yaw) odom <- base_link at this frame
        self.past = past
        self.obs = obs
        k = len(obs)
        self.k = k
        self.z_map = np.array([o.centroid for o in obs], dtype=float).reshape(k, 3)
        self.r_map = np.array([o.covariance for o in obs], dtype=float).reshape(k, 3, 3)
        self.cls = np.array([CLASS_NAMES.index(o.class_name) for o in obs], dtype=int)
        self.score = np.array([min(max(float(o.score), 0.0), 1.0) for o in obs])
        # calibrated P(real) and the log-likelihood ratio of one more detection (perception/calibrate.py)
        conf = [detection_confidence(o) for o in obs]
        self.p_true = np.array([c[0] for c in conf]).reshape(k)
        self.evidence = np.array([c[1] for c in conf]).reshape(k)
        self.extent = np.array([o.extent for o in obs], dtype=float).reshape(k, 3)
        # a lifted centroid from one partial view is off by a fraction of the object's size, whatever
        # its depth noise says: inflate the covariance so re-observations stay inside the gate
        floor = sigma_floor**2 + (size_fraction * np.max(self.extent[:, :2], axis=1)) ** 2 if k else np.zeros(0)
        self.r_map = self.r_map + floor[:, None, None] * np.eye(3)[None] if k else self.r_map
        # into the robot frame the lifter used: the measurement a pose-to-landmark factor explains
        c, s = math.cos(believed[2]), math.sin(believed[2])
        d = self.z_map[:, :2] - believed[:2]
        self.z_base = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], self.z_map[:, 2]])
        self.r_base = rotate_covs(-believed[2], self.r_map) if k else self.r_map


class MetricLayer:
    """iSAM2 over robot poses X(i) and landmarks L(j), with per-landmark semantics in numpy arrays."""

    # per-version caches their users set (absent on a new layer and on a copy)
    _world_cache: tuple  # semantic_map: the seen objects and relations
    _sat_cache: tuple  # hypotheses: which annotations the seen objects satisfy

    def __init__(self, cfg: MapConfig) -> None:
        self.cfg = cfg
        self.isam = gtsam.ISAM2()
        # the pose nodes in the graph, oldest first: X(id), the frame stamp and odometry of each
        self.node_ids: list[int] = []
        self.node_stamps: list[int] = []
        self.node_odom: list[np.ndarray] = []
        self.next_node = 0
        self.marginalized = 0  # pose nodes marginalized out (pose_window)
        self._marginal_factors = 0  # the first factors of the graph that hold marginalized poses (0 or 1)
        self.live = -1  # id of the newest pose node of a live (not re-analysed) frame
        self.live_odom = np.zeros(3)  # its odometry
        self.last_est = np.zeros(3)  # estimate of that node
        self.mean = np.zeros((0, 3))
        self.cov = np.zeros((0, 3, 3))
        self.alpha = np.zeros((0, NUM_CLASSES))
        self.extent = np.zeros((0, 3))
        self.n_obs = np.zeros(0, dtype=int)
        self.slot_logmiss = np.zeros((0, NUM_CLASSES))  # log P(an object in its slot escaped detection)
        # ... its frames' misses per bearing sector (mapping/sectors.py), each floored at a few looks' worth
        self.slot_sector = np.zeros((0, NUM_CLASSES, max(cfg.view_sectors, 1)))
        self.exist = np.zeros(0)  # log-odds that each landmark is a real object (detections vs misses)
        self.version = 0
        self.updates = 0  # iSAM2 updates applied (for benchmarks)

    # -- copy on write -------------------------------------------------------------------------
    def copy(self) -> "MetricLayer":
        new = MetricLayer.__new__(MetricLayer)
        new.cfg = self.cfg
        new.isam = gtsam.ISAM2(self.isam)  # pickle and deepcopy do not work on iSAM2
        new.node_ids = list(self.node_ids)
        new.node_stamps = list(self.node_stamps)
        new.node_odom = list(self.node_odom)
        new.next_node = self.next_node
        new.marginalized = self.marginalized
        new._marginal_factors = self._marginal_factors
        new.live = self.live
        new.live_odom = self.live_odom
        new.last_est = self.last_est.copy()
        for name in ("mean", "cov", "alpha", "extent", "n_obs", "slot_logmiss", "slot_sector", "exist"):
            setattr(new, name, getattr(self, name).copy())
        new.version = self.version
        new.updates = 0
        return new

    # -- queries -------------------------------------------------------------------------------
    @property
    def size(self) -> int:
        return len(self.n_obs)

    def classes(self) -> np.ndarray:
        c = getattr(self, "_classes", None)
        if c is None or c[0] != self.version:
            self._classes = c = (self.version, np.argmax(self.alpha, axis=1) if self.size else np.zeros(0, dtype=int))
        return c[1]

    def existing(self) -> np.ndarray:
        """Landmarks believed real (existence at least ``exist_threshold``): the worlds' seen objects."""
        return self.exist >= logit(self.cfg.exist_threshold)

    def kept(self) -> np.ndarray:
        """Landmarks not refuted (existence at least ``exist_floor``): believed ones, and uncertain ones
        the worlds hold as hypotheses (worth a closer look)."""
        return self.exist >= logit(self.cfg.exist_floor)

    def add_existence(self, rows: np.ndarray, delta: np.ndarray) -> None:
        """Add log-odds evidence to landmarks ``rows``; the version moves when one crosses the threshold."""
        before = (self.existing(), self.kept())
        self.exist[rows] = np.clip(self.exist[rows] + delta, -self.cfg.exist_clamp, self.cfg.exist_clamp)
        if not (np.array_equal(before[0], self.existing()) and np.array_equal(before[1], self.kept())):
            self.version += 1

    def sizes(self) -> np.ndarray:
        """Per-landmark size: the larger of the mean lifted extent and the class's default size.

        A lifter sees only the near surface (a box's front wall is 0.1 m deep), so the class size is a
        floor for footprints used in relations, slots and visibility."""
        c = getattr(self, "_sizes", None)
        if c is None or c[0] != self.version:
            self._sizes = c = (self.version, np.maximum(self.extent, CLASS_SIZES[self.classes()]) if self.size else self.extent)
        return c[1]

    def pose_at(self, odom: np.ndarray) -> np.ndarray | None:
        """The robot pose (map, x y yaw) this layer believes for odometry reading ``odom``."""
        if self.live < 0:
            return None
        return compose(self.last_est, between(self.live_odom, odom))

    def past_pose(self, stamp_ns: int, odom: np.ndarray) -> np.ndarray | None:
        if not self.node_stamps:
            return None
        p = self._nearest_node(stamp_ns)
        est = self.isam.calculateEstimatePose2(X(self.node_ids[p]))
        return compose(np.array([est.x(), est.y(), est.theta()]), between(self.node_odom[p], odom))

    def drift_since_node(self, odom: np.ndarray) -> float:
        if self.live < 0:
            return 0.0
        return float(np.hypot(*(odom[:2] - self.live_odom[:2])))

    def _nearest_node(self, stamp_ns: int) -> int:
        """The position (in ``node_ids``) of the last node at or before ``stamp_ns``, else the nearest."""
        st = np.asarray(self.node_stamps)
        before = np.nonzero(st <= stamp_ns)[0]
        return int(before[-1]) if len(before) else int(np.argmin(np.abs(st - stamp_ns)))

    # -- updates -------------------------------------------------------------------------------
    def _odom_noise(self, delta: np.ndarray):
        cfg = self.cfg
        d = float(np.hypot(delta[0], delta[1]))
        sx = cfg.odom_sigma_base[0] + cfg.odom_sigma_per_m * d
        sy = cfg.odom_sigma_base[1] + cfg.odom_sigma_per_m * d
        sth = cfg.odom_sigma_base[2] + cfg.odom_yaw_sigma_per_rad * abs(delta[2]) + cfg.odom_yaw_sigma_per_m * d
        return gtsam.noiseModel.Diagonal.Sigmas(np.array([sx, sy, sth]))

    def _pose_node(self, fo: FrameObservations, graph, values) -> tuple[int, np.ndarray]:
        """The pose node (its id) for this frame: reuse one at the same stamp, else add it with its factor."""
        if self.node_stamps:
            if fo.stamp_ns in self.node_stamps:
                i = self.node_ids[self.node_stamps.index(fo.stamp_ns)]
                est = self.isam.calculateEstimatePose2(X(i))
                return i, np.array([est.x(), est.y(), est.theta()])
            # a re-analysed past frame links to the node before it; a live frame to the newest
            if fo.past or self.live < 0:
                p = self._nearest_node(fo.stamp_ns)
                j, odom_j = self.node_ids[p], self.node_odom[p]
            else:
                j, odom_j = self.live, self.live_odom
            est_j = self.isam.calculateEstimatePose2(X(j))
            delta = between(odom_j, fo.odom)
            i = self.next_node
            graph.add(gtsam.BetweenFactorPose2(X(j), X(i), gtsam.Pose2(*delta), self._odom_noise(delta)))
            guess = compose(np.array([est_j.x(), est_j.y(), est_j.theta()]), delta)
        else:
            i = self.next_node
            guess = fo.believed.copy()
            noise = gtsam.noiseModel.Diagonal.Sigmas(np.asarray(self.cfg.prior_sigmas, dtype=float))
            graph.add(gtsam.PriorFactorPose2(X(0), gtsam.Pose2(*guess), noise))
        values.insert(X(i), gtsam.Pose2(*guess))
        self.next_node = i + 1
        self.node_ids.append(i)
        self.node_stamps.append(fo.stamp_ns)
        self.node_odom.append(fo.odom.copy())
        if not fo.past:
            self.live = i
            self.live_odom = self.node_odom[-1]
        return i, guess

    def apply(self, fo: FrameObservations, entries: tuple) -> list[int]:
        """Add this frame's associated observations; return the landmark index of each entry.

        ``entries`` are ``(k, Assoc.LANDMARK, j)`` (observation k of landmark j), ``(k, Assoc.NEW)`` (a new
        landmark) or ``(k, Assoc.HYPOTHESIS, mean, cov)`` (a language hypothesis confirmed: a new landmark whose prior is the
        hypothesis, as a GTSAM prior factor).
        """
        if not entries:
            return []
        graph = gtsam.NonlinearFactorGraph()
        values = gtsam.Values()
        i, pose = self._pose_node(fo, graph, values)
        out: list[int] = []
        touched: list[int] = []
        c, s = math.cos(pose[2]), math.sin(pose[2])
        for e in entries:
            k = e[0]
            zb = fo.z_base[k]
            rb = fo.r_base[k]
            if e[1] == Assoc.LANDMARK:
                j = int(e[2])
                # detected again: the detection itself (p_detect vs the spot's false-detection rate) and its score
                gain = math.log(self.cfg.p_detect / self.cfg.false_detection_rate) + fo.evidence[k]
                self.exist[j] = float(np.clip(self.exist[j] + gain, -self.cfg.exist_clamp, self.cfg.exist_clamp))
            else:
                j = self._new_landmark(fo, k, pose, c, s, values, graph, e)
            b, r, cov_br = bearing_range(zb, rb[:2, :2])
            noise: gtsam.noiseModel.Base = gtsam.noiseModel.Gaussian.Covariance(cov_br)
            if self.cfg.huber_k > 0:  # lifted centroids have outliers (partial views): a robust kernel
                noise = gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.Huber.Create(self.cfg.huber_k), noise)
            graph.add(gtsam.BearingRangeFactor2D(X(i), L(j), gtsam.Rot2(b), r, noise))
            self._semantic_update(j, fo, k)
            out.append(j)
            touched.append(j)
        self.isam.update(graph, values)
        self.updates += 1
        self._refresh(touched)
        self.version += 1
        return out

    def over_window(self) -> bool:
        """More pose nodes than ``pose_window`` (never with the default 0): ``bound_poses`` is due."""
        w = self.cfg.pose_window
        return w > 0 and len(self.node_ids) > w

    def bound_poses(self) -> int:
        """Marginalize out the oldest pose nodes (never the live one), keeping the newest half of the
        window, and rebuild the iSAM2 from the rest plus their marginal; returns how many went.

        The factors on the old poses, and the marginal factor an earlier call left, are linearized at the
        current estimate; the old poses are eliminated (exact for the linearized problem) and what remains
        on the variables they touched (the oldest kept pose, the landmarks they saw) becomes one Gaussian
        factor held at its linearization point (``LinearContainerFactor``). One such factor at most: its
        size is bounded by the landmarks', not by the run's length."""
        keep_n = self.cfg.pose_window // 2
        order = [p for p in range(len(self.node_ids)) if self.node_ids[p] != self.live]
        drop = {X(self.node_ids[p]) for p in order[: max(0, len(self.node_ids) - keep_n)]}
        if not drop:
            return 0
        est = self.isam.calculateEstimate()
        factors = self.isam.getFactorsUnsafe()
        old, kept = gtsam.NonlinearFactorGraph(), gtsam.NonlinearFactorGraph()
        for k in range(factors.size()):
            f = factors.at(k)
            if f is None:
                continue
            (old if k < self._marginal_factors or any(key in drop for key in f.keys()) else kept).add(f)
        lin = old.linearize(est)
        sep = [key for key in lin.keyVector() if key not in drop]
        graph = gtsam.NonlinearFactorGraph()  # the marginal first: its index stays below _marginal_factors
        if sep:
            graph.add(gtsam.LinearContainerFactor(gtsam.JacobianFactor(lin.marginal(sep)), est))
        self._marginal_factors = graph.size()
        graph.push_back(kept)
        values = gtsam.Values(est)
        for key in drop:
            values.erase(key)
        self.isam = gtsam.ISAM2()
        self.isam.update(graph, values)
        keep = [p for p in range(len(self.node_ids)) if X(self.node_ids[p]) not in drop]
        self.node_ids = [self.node_ids[p] for p in keep]
        self.node_stamps = [self.node_stamps[p] for p in keep]
        self.node_odom = [self.node_odom[p] for p in keep]
        self.marginalized += len(drop)
        self._refresh([])
        self.version += 1
        return len(drop)

    def _new_landmark(self, fo, k, pose, c, s, values, graph, e) -> int:
        zb = fo.z_base[k]
        guess = np.array([pose[0] + c * zb[0] - s * zb[1], pose[1] + s * zb[0] + c * zb[1], zb[2]])
        j = self.size
        values.insert(L(j), gtsam.Point2(guess[0], guess[1]))
        if e[1] == Assoc.HYPOTHESIS:
            mean = np.asarray(e[2], dtype=float)
            cov = np.asarray(e[3], dtype=float).reshape(3, 3)
            prior_mean, prior_cov = mean[:2], cov[:2, :2]
            z0, zvar0 = float(mean[2]), float(cov[2, 2])
        else:
            prior_mean, prior_cov = guess[:2], np.eye(2) * self.cfg.landmark_prior_sigma**2
            z0, zvar0 = float(guess[2]), 1e4
        graph.add(gtsam.PriorFactorPoint2(L(j), gtsam.Point2(*prior_mean), gtsam.noiseModel.Gaussian.Covariance(prior_cov)))
        self.mean = np.vstack([self.mean, [[guess[0], guess[1], z0]]])
        cv = np.zeros((1, 3, 3))
        cv[0, :2, :2] = fo.r_map[k][:2, :2]
        cv[0, 2, 2] = zvar0
        self.cov = np.concatenate([self.cov, cv])
        self.alpha = np.vstack([self.alpha, np.full((1, NUM_CLASSES), self.cfg.dirichlet_prior)])
        self.extent = np.vstack([self.extent, fo.extent[k : k + 1]])
        self.n_obs = np.append(self.n_obs, 0)
        self.slot_logmiss = np.vstack([self.slot_logmiss, np.zeros((1, NUM_CLASSES))])
        self.slot_sector = np.concatenate([self.slot_sector, np.zeros((1,) + self.slot_sector.shape[1:])])
        self.exist = np.append(self.exist, np.clip(logit(fo.p_true[k]), -self.cfg.exist_clamp, self.cfg.exist_clamp))
        return j

    def _semantic_update(self, j: int, fo: FrameObservations, k: int) -> None:
        # class: a Dirichlet over classes, each detection adds its score as evidence
        self.alpha[j, fo.cls[k]] += max(fo.score[k], 0.05)
        # height: scalar Kalman update (z is independent of the planar poses)
        zvar = float(fo.r_map[k][2, 2]) + 1e-6
        p = self.cov[j, 2, 2]
        g = p / (p + zvar)
        self.mean[j, 2] += g * (fo.z_map[k, 2] - self.mean[j, 2])
        self.cov[j, 2, 2] = (1 - g) * p
        n = self.n_obs[j]
        self.extent[j] = (self.extent[j] * n + fo.extent[k]) / (n + 1)
        self.n_obs[j] = n + 1

    def _refresh(self, touched: list[int]) -> None:
        # the estimates of the variables read, one by one: the same retraction of the same delta as the whole
        # estimate, without retracting every pose of the window into a new Values each update
        isam = self.isam
        if self.live >= 0:
            last = isam.calculateEstimatePose2(X(self.live))
            self.last_est = np.array([last.x(), last.y(), last.theta()])
        for j in range(self.size):
            p = isam.calculateEstimatePoint2(L(j))
            self.mean[j, 0], self.mean[j, 1] = p[0], p[1]
        for j in set(touched):  # marginals cost ~0.1 ms each: refresh the ones observed now
            self.cov[j, :2, :2] = self.isam.marginalCovariance(L(j))
