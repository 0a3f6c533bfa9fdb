"""The semantic map: a Rao-Blackwellized particle filter over compact semantic graphs.

Each particle samples data associations and language hypotheses; conditioned on them, its metric layer
(GTSAM iSAM2: Pose2 robot poses, Point2 landmarks, bearing-range detection factors) is solved exactly.
See docs/mapping.md for the model, the priors and the design choices.
"""

from __future__ import annotations

import math
import time
from functools import partial
from typing import Callable, Iterable, Mapping, Sequence

import numpy as np
from scipy.special import gammaincinv

from ..classes import BY_NAME, CLASS_NAMES, CONTAINERS, SUPPORTS
from ..messages import Annotation, Frame, Observation3D, WorldHypothesis, WorldObject, WorldRelation
from ..perception.calibrate import logit
from ..transforms import Transform
from . import hypotheses as hyp
from .config import MapConfig
from .geometry import apply_points, compose, inverse, pose2_of, rotate_covs
from .keyframes import KeyframeStore
from .keys import Assoc, Parent
from .metric import FrameObservations, MetricLayer
from .particle import Particle, slot_points
from .sectors import capped_add, sector_of
from .streams import SequentialStreams, Streams
from .visibility import ExploredGrid, View

_LOG2PI = math.log(2 * math.pi)
GIVE_UP_SLOT_LOGMISS = math.log(0.2)  # a container given up on keeps a fifth of its weight per give-up
TAKEN_RADIUS_M = 0.25  # landmarks this near a taken object were that object (particles' maps differ by centimetres)
# by class index: a container (a slot inside it) or a support (a slot on it)
_CONTAINER_CLASS = np.array([c in CONTAINERS for c in CLASS_NAMES])
_SLOT_CLASS = np.array([c in CONTAINERS or c in SUPPORTS for c in CLASS_NAMES])


def logsumexp(a: np.ndarray) -> float:
    m = float(np.max(a))
    if m == -math.inf:
        return m
    return m + math.log(float(np.sum(np.exp(a - m))))


def _xyz(v) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def sample_index(rng: np.random.Generator, probs: np.ndarray) -> int:
    """One draw from a discrete distribution (rng.choice is ~20x slower for small arrays)."""
    return index_of_uniform(rng.random(), probs)


def index_of_uniform(u: float, probs: np.ndarray) -> int:
    """The discrete draw a uniform ``u`` in [0, 1) gives (inverse CDF)."""
    c = np.cumsum(probs)
    return min(int(np.searchsorted(c, u * c[-1], side="right")), len(probs) - 1)


def suppress_duplicates(obs: list[Observation3D], fraction: float) -> list[Observation3D]:
    """3D non-maximum suppression: one object split into two boxes by a detector is one observation.

    ``obs`` sorted by score; an observation is dropped when a kept one of the same class has its centre
    within ``fraction`` of the larger footprint (at least 10 cm) in xy.
    """
    kept: list[Observation3D] = []
    for o in obs:
        dup = False
        for k in kept:
            if k.class_name != o.class_name:
                continue
            size = max(float(np.max(k.extent[:2])), float(np.max(o.extent[:2])), BY_NAME[o.class_name].size[0])
            if np.hypot(*(np.asarray(k.centroid[:2]) - np.asarray(o.centroid[:2]))) < max(0.1, fraction * size):
                dup = True
                break
        if not dup:
            kept.append(o)
    return kept


MIN_P_DETECT = 0.05  # a detection probability below this is taken as this (misses stay finite evidence)


class SemanticMap:
    """A distribution over world models; see ``docs/mapping.md``.

    ``predict`` takes odometry (odom <- base_link), ``observe`` a frame with its 3D observations and
    the classes the current detectors can see, ``annotate`` language annotations. ``hypotheses``
    returns one ``WorldHypothesis`` per particle (weights sum to 1).
    """

    def __init__(self, config: MapConfig | None = None, rng: np.random.Generator | None = None, *,
                 streams: Streams | None = None) -> None:
        self.config = cfg = config or MapConfig()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        # each random decision's stream (streams.DecisionStreams: common random numbers across runs)
        self.streams: Streams = streams if streams is not None else SequentialStreams(self.rng)
        self._event_frame, self._event = -1, 0
        layer = MetricLayer(cfg)
        self.particles: list[Particle] = [Particle(layer) for _ in range(cfg.particles)]
        self.grid = ExploredGrid(cfg)
        self.keyframes = KeyframeStore(cfg.keyframe_stride, cfg.keyframe_capacity)
        self.annotations: list[Annotation] = []
        self.warnings: list[str] = []
        self.mapped: set[str] = set()  # every class mapped so far
        self._p_detect = np.full(len(CLASS_NAMES), cfg.p_detect)  # per class: set_detection
        self._odom: Transform | None = None
        self._odom_stamp = -1
        self._believed_offset: np.ndarray | None = None  # map <- odom as the frames believe it
        self._last_odom: Transform | None = None
        self._gate = float(2.0 * gammaincinv(1.5, cfg.gate_probability))  # chi-square(3) quantile
        self.frames = 0
        self.resamples = 0
        self.marginalized = 0  # pose nodes marginalized (pose_window), all layers
        self._upkeep_due = False
        self.last_stats: dict[str, float] = {}

    # -- inputs --------------------------------------------------------------------------------
    def set_detection(self, p_by_class: Mapping[str, float]) -> None:
        """How likely the detectors now running find a visible object, per class (their measured recall at
        their operating thresholds: ``DetectorBank.detection_probability``). The map trusts no detector more
        than ``MapConfig.p_detect``, which classes not named keep; a miss of a class found less reliably is
        weaker evidence against it (and the spot's false-detection rate scales with it, so a repeated
        detection is worth the same)."""
        p = np.full(len(CLASS_NAMES), self.config.p_detect)
        for c, v in p_by_class.items():
            if c in BY_NAME:
                if not (math.isfinite(v) and 0.0 <= v <= 1.0):
                    raise ValueError(f"detection probability of {c} must be in [0, 1], got {v!r}")
                p[CLASS_NAMES.index(c)] = min(self.config.p_detect, max(v, MIN_P_DETECT))
        self._p_detect = p

    def predict(self, odom_pose: Transform, stamp_ns: int) -> None:
        """Odometry (odom <- base_link). Pose nodes are added lazily, at frames that observe something:
        poses with only odometry factors would be marginalized out anyway."""
        self._odom = odom_pose
        self._odom_stamp = int(stamp_ns)

    def annotate(self, annotations: Iterable[Annotation]) -> None:
        """Add language annotations; particles that do not satisfy one sample a hypothesis for it."""
        self.upkeep()
        for a in annotations:
            why = hyp.check_annotation(a)
            if why:
                self.warnings.append(why)
                continue
            if all(str(a) != str(b) for b in self.annotations):
                self.annotations.append(a)
        self._ensure_annotations()

    def _distinct_layers(self) -> list[MetricLayer]:
        """Each metric layer once (copies made by resampling share theirs until they diverge)."""
        return list({id(p.layer): p.layer for p in self.particles}.values())

    def give_up(self, xy, radius: float = 0.6) -> int:
        """The robot looked at ``xy`` (or could not get there) and found nothing it believes: refute the
        hypotheses within ``radius`` in every particle (and what hangs off them) and the uncertain
        landmarks there, and count the place as explored, so annotations are hypothesized elsewhere.
        Believed landmarks stay. Returns how many hypotheses and landmarks were refuted."""
        xy = np.asarray(xy, dtype=float)[:2]
        done = 0
        floor = logit(self.config.exist_floor)
        for lay in self._distinct_layers():
            if not lay.size:
                continue
            near = np.nonzero((np.linalg.norm(lay.mean[:, :2] - xy, axis=1) <= radius) & lay.kept() & ~lay.existing())[0]
            if len(near):
                lay.add_existence(near, np.minimum(floor - 0.5 - lay.exist[near], 0.0))
                done += len(near)
        slots = {}
        for p in self.particles:
            for q in [q for q in p.predicted if np.hypot(*(q.mean[:2] - xy)) <= radius]:
                if p.find(q.id) is not None:
                    if q.parent is not None and q.parent[0] == Parent.LANDMARK and q.relation in ("inside", "on"):
                        slots[(id(p.layer), int(q.parent[1]), q.cls)] = p.layer
                    p.remove(q.id)
                    done += 1
        for (_, j, c), lay in slots.items():
            # the container keeps a share of its chance of holding the class (the camera may not have
            # seen into it): re-sampling prefers other containers and unexplored space
            if j < lay.size:
                lay.slot_logmiss[j, c] += GIVE_UP_SLOT_LOGMISS
        self.grid.mark_disc(xy, radius)
        self._ensure_annotations()
        return done

    def take(self, xy, class_name: str, radius: float = TAKEN_RADIUS_M) -> int:
        """The arm took an object of ``class_name`` from ``xy``: in every particle the landmarks within
        ``radius`` are refuted (as far as the clamp goes; views of something there later can still bring
        one back), the taken class and every class that is not a container or support (what the
        detectors saw on that spot was the taken object, whatever they called it: the crackers-box
        detector fires on the red ball in its box), so the next task does not go back to an object
        that is in the gripper. The container it was in stays. Returns how many landmarks were refuted."""
        xy = np.asarray(xy, dtype=float)[:2]
        taken = CLASS_NAMES.index(class_name) if class_name in BY_NAME else -1
        done = 0
        for lay in self._distinct_layers():
            if not lay.size:
                continue
            cls = lay.classes()
            rows = np.nonzero((np.linalg.norm(lay.mean[:, :2] - xy, axis=1) <= radius) & lay.kept()
                              & ((cls == taken) | ~_SLOT_CLASS[cls]))[0]
            if len(rows):
                lay.add_existence(rows, -self.config.exist_clamp - lay.exist[rows])
                done += len(rows)
        return done

    def note_structure(self, walls: np.ndarray, bounds: Sequence[float], resolution: float) -> None:
        """The lidar grid's occupied cells (``OccupancyGrid.walls``): walls and cabinets leave the prior over
        unexplored space, and new objects are hypothesized clear of them (``visibility.Structure``)."""
        self.grid.note_walls(walls, bounds, resolution)

    def clear_annotations(self) -> None:
        """Forget language hypotheses (a new task); seen objects stay."""
        self.annotations = []
        for p in self.particles:
            p.predicted = []

    def observe(self, frame: Frame, observations: Sequence[Observation3D], mapped_classes: Iterable[str]) -> None:
        """Update every particle from one frame: association, weights, negative evidence, resampling."""
        self.upkeep()
        mapped = {c for c in mapped_classes if c in BY_NAME}
        self.mapped |= mapped
        odom = self._odom if self._odom is not None else frame.base_pose
        self._last_odom = odom
        self.keyframes.offer(frame, odom, frozenset(mapped))
        view = View(frame, self.config)
        self.grid.mark(view)
        self._update(frame, view, observations, mapped, odom, past=False)
        self.frames += 1
        self._ensure_annotations()
        self._normalize()
        if self.effective_sample_size() < self.config.resample_threshold * len(self.particles):
            self._resample()

    def reanalyze(self, detect_and_lift: Callable[[Frame], list[Observation3D]], classes: Iterable[str]) -> float:
        """Run new detectors over the stored keyframes and update the map; return the seconds it took."""
        t0 = time.perf_counter()
        classes = {c for c in classes if c in BY_NAME}
        for kf in self.keyframes:
            new = classes - kf.mapped
            if not new:
                continue
            self.upkeep()
            frame = kf.frame()
            obs = [o for o in detect_and_lift(frame) if o.class_name in new]
            self._update(frame, View(frame, self.config), obs, new, kf.odom, past=True)
            self._normalize()
        self.keyframes.mark_mapped(classes)
        self.mapped |= classes
        self._ensure_annotations()
        self._normalize()
        if self.effective_sample_size() < self.config.resample_threshold * len(self.particles):
            self._resample()
        return time.perf_counter() - t0

    # -- outputs -------------------------------------------------------------------------------
    def weights(self) -> np.ndarray:
        lw = np.array([p.log_w for p in self.particles])
        w = np.exp(lw - lw.max())
        return w / w.sum()

    def pose_nodes(self) -> int:
        """The most pose nodes any particle's graph holds now (at most about ``pose_window`` with one)."""
        return max(len(p.layer.node_ids) for p in self.particles)

    def effective_sample_size(self) -> float:
        w = self.weights()
        return float(1.0 / np.sum(w * w))

    def robot_pose(self, i: int) -> Transform:
        p = self.particles[i]
        odom = self._odom if self._odom is not None else self._last_odom
        if odom is None:
            return Transform()
        est = p.layer.pose_at(pose2_of(odom))
        if est is None:
            return odom if self._believed_offset is None else Transform.from_xy_yaw(*compose(self._believed_offset, pose2_of(odom)))
        return Transform.from_xy_yaw(*est)

    def hypotheses(self) -> list[WorldHypothesis]:
        """One world per particle, in particle order, weights normalized."""
        w = self.weights()
        out = []
        for i, p in enumerate(self.particles):
            seen, seen_rels = self._seen_world(p.layer)
            objs = list(seen)
            for q in p.predicted:
                objs.append(WorldObject(q.id, q.class_name, _xyz(q.mean), q.size, 0.0, True, 1.0))
            rels = list(seen_rels)
            for q in p.predicted:
                if q.parent is not None:
                    ref = f"obj{q.parent[1]}" if q.parent[0] == Parent.LANDMARK else q.parent[1]
                    rels.append(WorldRelation(q.id, q.relation or "near", ref))
            out.append(WorldHypothesis(tuple(objs), tuple(rels), float(w[i]), self.robot_pose(i), i))
        return out

    @staticmethod
    def _seen_world(lay: MetricLayer) -> tuple[tuple[WorldObject, ...], tuple[WorldRelation, ...]]:
        """The seen objects and their relations of one layer (cached: particles share layers)."""
        cache = getattr(lay, "_world_cache", None)
        key = (lay.version, lay.exist.tobytes())  # existence moves without a new version
        if cache is not None and cache[0] == key:
            return cache[1], cache[2]
        classes = lay.classes()
        real = lay.existing()
        objs = []
        for j in np.nonzero(lay.kept())[0]:  # uncertain landmarks are hypotheses: worth a closer look
            a = lay.alpha[j]
            objs.append(WorldObject(f"obj{j}", CLASS_NAMES[classes[j]], _xyz(lay.mean[j]),
                                    _xyz(lay.sizes()[j]), 0.0, not bool(real[j]),
                                    float(a[classes[j]] / a.sum()), float(1.0 / (1.0 + math.exp(-lay.exist[j]))),
                                    int(lay.n_obs[j])))
        rels = tuple(WorldRelation(f"obj{a}", r, f"obj{b}") for a, r, b in hyp.seen_relations(lay))
        lay._world_cache = (key, tuple(objs), rels)
        return lay._world_cache[1], rels

    def best(self) -> WorldHypothesis:
        hs = self.hypotheses()
        return max(hs, key=lambda h: h.weight)

    # -- the update ----------------------------------------------------------------------------
    def _update(self, frame: Frame, view: View, observations, mapped: set[str], odom: Transform, *, past: bool) -> None:
        cfg = self.config
        t0 = time.perf_counter()
        obs = [o for o in observations if o.class_name in mapped and np.all(np.isfinite(o.centroid))
               and np.all(np.isfinite(o.covariance))]
        obs.sort(key=lambda o: -o.score)  # confident detections claim objects first
        obs = suppress_duplicates(obs, cfg.duplicate_fraction)
        believed = pose2_of(frame.base_pose)
        odom2 = pose2_of(odom)
        if not past:
            self._believed_offset = compose(believed, inverse(odom2))
        fo = FrameObservations(frame.stamp_ns, believed, odom2, obs, past=past, sigma_floor=cfg.obs_sigma_floor,
                               size_fraction=cfg.obs_sigma_size_fraction)
        mapped_idx = np.array(sorted(CLASS_NAMES.index(c) for c in mapped), dtype=int)

        if not cfg.share_layers:  # the baseline: one iSAM2 per particle, updated for every particle
            owned: set[int] = set()
            for p in self.particles:
                if id(p.layer) in owned:
                    p.layer = p.layer.copy()
                owned.add(id(p.layer))
        layers = {id(lay): lay for lay in self._distinct_layers()}
        pre = {lid: self._layer_likelihoods(lay, fo) for lid, lay in layers.items()}

        # 1. per particle: sample associations, multiply the weight by the normalizer
        sigs = []
        event = self._next_event()
        for i, p in enumerate(self.particles):
            sigs.append(self._associate(p, fo, pre[id(p.layer)], (*event, i)))
        t_assoc = time.perf_counter()

        # 2. per distinct (layer, association) group: one iSAM2 update, copying shared layers on write
        groups: dict[tuple, list[int]] = {}
        for i, p in enumerate(self.particles):
            groups.setdefault((id(p.layer), sigs[i][0]), []).append(i)
        by_layer: dict[int, list[tuple]] = {}
        for key in groups:
            by_layer.setdefault(key[0], []).append(key)
        updates = 0
        applied: list[tuple[tuple, MetricLayer, list[int]]] = []
        for lid, keys in by_layer.items():
            lay = layers[lid]
            keys.sort(key=lambda k: (len(k[1]) != 0, -len(groups[k])))  # an unchanged group keeps it
            targets = {keys[0]: lay}
            for k in keys[1:]:
                targets[k] = lay.copy()
            for k in keys:
                tl = targets[k]
                applied.append((k, tl, tl.apply(fo, k[1])))
                updates += bool(k[1])
        # each group's negative evidence reads and writes its own layer only, so all of them are asked of
        # the view in one visibility pass (the same numbers as one pass per group, for the cost of one)
        self._seen_negative_evidence(fo, view, [(tl, k[1], groups[k], pre[k[0]]) for k, tl, _idx in applied], mapped_idx)
        for k, tl, idx in applied:
            for i in groups[k]:
                p = self.particles[i]
                p.layer = tl
                self._confirm_hypotheses(p, k[1], idx, sigs[i][1])
        t_metric = time.perf_counter()

        # 3. per particle: negative evidence on its hypotheses of mapped classes
        self._hypothesis_negative_evidence(fo, view, mapped_idx, [s[1] for s in sigs])
        for p in self.particles:
            p.follow_parents(cfg.slot_sigma_xy)
        self._upkeep_due = bool(cfg.pose_window)
        t1 = time.perf_counter()
        self.last_stats = {
            "observations": len(obs), "layers": len({id(p.layer) for p in self.particles}), "isam_updates": updates,
            "associate_s": t_assoc - t0, "metric_s": t_metric - t_assoc, "negative_s": t1 - t_metric, "total_s": t1 - t0,
        }

    def upkeep(self) -> int:
        """Work an update leaves for later, done before the next change to the map, or earlier by a
        caller with time to spare (the live node, once a cycle's command is out): compress the newest
        keyframe; with ``pose_window``, marginalize the oldest poses of one layer over the window.
        Returns the poses marginalized. Where it runs does not change the map: always after the update
        that made it due and before the next observe, annotate or re-analysis."""
        self.keyframes.compress()
        if not self._upkeep_due:
            return 0
        self._upkeep_due = False
        n = self._bound_poses()
        self.marginalized += n
        return n

    def _bound_poses(self) -> int:
        """One layer a frame (the one with the most pose nodes over the window) has its oldest poses
        marginalized, so the rebuilds of layers that grew in step are spread over frames."""
        layers = [lay for lay in self._distinct_layers() if lay.over_window()]
        if not layers:
            return 0
        return max(layers, key=lambda lay: len(lay.node_ids)).bound_poses()

    def _layer_likelihoods(self, lay: MetricLayer, fo: FrameObservations) -> dict:
        """What all holders of one layer share: the particle-frame observations and landmark likelihoods."""
        cfg = self.config
        pose = lay.past_pose(fo.stamp_ns, fo.odom) if fo.past else lay.pose_at(fo.odom)
        corr = np.zeros(3) if pose is None else compose(pose, inverse(fo.believed))  # particle map <- believed map
        zp = apply_points(corr, fo.z_map)
        rp = rotate_covs(corr[2], fo.r_map) if fo.k else fo.r_map
        drift = lay.drift_since_node(fo.odom) if not fo.past else 0.0
        rp = rp + np.diag([(cfg.pose_sigma_per_m * drift) ** 2] * 2 + [0.0])
        m = lay.size
        loglik = np.full((fo.k, m), -np.inf)
        if fo.k and m:
            d = zp[:, None, :] - lay.mean[None, :, :]
            s = rp[:, None] + lay.cov[None, :]
            sinv = np.linalg.inv(s)
            maha = np.einsum("kmi,kmij,kmj->km", d, sinv, d)
            _, logdet = np.linalg.slogdet(s)
            ll = -0.5 * (maha + logdet + 3 * _LOG2PI)
            cls_term = lay.alpha[:, fo.cls].T / lay.alpha.sum(axis=1)[None, :]
            ok = (maha <= self._gate) & (cls_term >= cfg.class_gate)  # chi-square gate and class gate
            loglik = np.where(ok, ll + np.log(np.maximum(cls_term, 1e-300)), -np.inf)
        return {"corr": corr, "zp": zp, "rp": rp, "loglik": loglik}

    def _associate(self, p: Particle, fo: FrameObservations, pre: dict, key: tuple[int, ...] = ()) -> tuple[tuple, dict]:
        cfg = self.config
        if not fo.k:
            return (), {}
        zp, rp, loglik = pre["zp"], pre["rp"], pre["loglik"]
        preds = p.predicted
        np_ = len(preds)
        if np_:
            pm = np.array([q.mean for q in preds])
            pc = np.array([q.cov for q in preds])
            pcls = np.array([q.cls for q in preds])
            d = zp[:, None, :] - pm[None]
            s = rp[:, None] + pc[None]
            maha = np.einsum("kmi,kmij,kmj->km", d, np.linalg.inv(s), d)
            _, logdet = np.linalg.slogdet(s)
            hl = -0.5 * (maha + logdet + 3 * _LOG2PI)
            hl = np.where((maha <= self._gate) & (pcls[None, :] == fo.cls[:, None]), hl, -np.inf)
        else:
            hl = np.zeros((fo.k, 0))
        used_l = np.zeros(loglik.shape[1], dtype=bool)
        used_h = np.zeros(np_, dtype=bool)
        entries: list[tuple] = []  # (k, Assoc, ...) per associated observation
        confirmed: dict[int, str] = {}  # entry position -> predicted id
        log_new = math.log(cfg.new_object_rate * cfg.new_object_density)
        log_w = 0.0
        ordinal: dict[int, int] = {}  # observations of a class so far: the draw's key, not its position
        for k in range(fo.k):
            ck = int(fo.cls[k])
            ordinal[ck] = ordinal.get(ck, -1) + 1
            ll = np.where(used_l, -np.inf, loglik[k])
            lh = np.where(used_h, -np.inf, hl[k])
            log_clutter = math.log(cfg.clutter_rate * cfg.new_object_density * max(1.0 - fo.p_true[k], 1e-3))
            terms = np.concatenate([ll, lh, [log_new, log_clutter]])
            eta = logsumexp(terms)
            log_w += eta
            probs = np.exp(terms - eta)
            c = index_of_uniform(self.streams.uniform("associate", *key, ck, ordinal[ck]), probs)
            nl = len(ll)
            if c < nl:
                used_l[c] = True
                entries.append((k, Assoc.LANDMARK, c))
            elif c < nl + np_:
                h = c - nl
                used_h[h] = True
                q = preds[h]
                confirmed[len(entries)] = q.id
                entries.append((k, Assoc.HYPOTHESIS, tuple(np.round(q.mean, 9)), tuple(np.round(q.cov.ravel(), 12))))
            elif c == nl + np_:
                entries.append((k, Assoc.NEW))
            # else clutter: no entry
        p.log_w += log_w
        return tuple(entries), {"confirmed": confirmed, "used_h": {preds[h].id for h in np.nonzero(used_h)[0]}}

    def _confirm_hypotheses(self, p: Particle, entries: tuple, idx: list[int], info: dict) -> None:
        """A hypothesis that got a detection becomes a seen landmark; its dependants now hang off it."""
        for pos, pid in info.get("confirmed", {}).items():
            j = idx[pos]
            for q in p.predicted:
                if q.parent == (Parent.PREDICTED, pid):
                    q.parent = (Parent.LANDMARK, j)
            p.predicted = [q for q in p.predicted if q.id != pid]

    def _sector_cap(self, cls) -> np.ndarray:
        """The most miss evidence one bearing sector gives class(es) ``cls``: ``sector_looks`` confident looks."""
        return self.config.sector_looks * np.log1p(-self._p_detect[cls])

    def _expected_log_miss(self, vis: np.ndarray, cls) -> np.ndarray:
        """log P(no detection) of objects of class(es) ``cls`` visible by ``vis``."""
        return np.log1p(-self._p_detect[cls] * vis)

    def _seen_negative_evidence(self, fo, view: View, groups: list[tuple[MetricLayer, tuple, list[int], dict]],
                                mapped_idx: np.ndarray) -> None:
        """Seen objects of mapped classes that should have been detected and were not, and their slots
        (inside a container, on a support) that should have shown an object: per (layer, association)
        group ``(layer, entries, members, layer likelihoods)``, each with its own layer, in one
        visibility pass for all of them."""
        if not len(mapped_idx):
            return
        plans, parts = [], []
        for lay, entries, members, pre in groups:
            plan = self._seen_queries(lay, fo, entries, mapped_idx, pre)
            if plan is not None:
                plans.append((lay, members, plan))
                parts += plan["parts"]
        if not plans:
            return
        vis = iter(view.visibility_many(parts))
        for lay, members, plan in plans:
            self._seen_apply(lay, fo, view, members, mapped_idx, plan, [next(vis) for _ in plan["parts"]])

    def _seen_queries(self, lay: MetricLayer, fo, entries, mapped_idx, pre) -> dict | None:
        """What one group's negative evidence asks of the view: its landmarks of mapped classes not
        detected now, and the points over its slots."""
        if not lay.size:
            return None
        corr_inv = inverse(pre["corr"])
        pts = apply_points(corr_inv, lay.mean)  # into the frame's believed map, where the camera pose lives
        sizes = lay.sizes()
        half = np.clip(np.min(sizes[:, :2], axis=1) / 2, 0.03, 0.5)
        classes = lay.classes()
        hit = np.zeros(lay.size, dtype=bool)
        for e in entries:
            if e[1] == Assoc.LANDMARK:
                hit[e[2]] = True
        # seen objects of mapped classes that should have been detected and were not
        cand = np.isin(classes, mapped_idx) & ~hit
        cand[len(cand) - sum(1 for e in entries if e[1] != Assoc.LANDMARK):] = False  # landmarks born this frame
        parts: list[tuple] = []
        plan: dict = {"pts": pts, "sizes": sizes, "classes": classes, "cand": cand if cand.any() else None, "parts": parts}
        if plan["cand"] is not None:
            parts.append((pts[cand], half[cand], None))
        # slots (inside a container, on a support): would an object there have been seen?
        slot_ok = _SLOT_CLASS[classes]
        if slot_ok.any():
            sp = pts[slot_ok].copy()
            ext = sizes[slot_ok]
            inside = _CONTAINER_CLASS[classes[slot_ok]]
            sp[:, 2] = np.where(inside, sp[:, 2] - ext[:, 2] / 2 + 0.08, sp[:, 2] + ext[:, 2] / 2 + 0.06)
            grid = slot_points(sp, ext[:, :2])
            tol = np.repeat(np.where(inside, self.config.slot_occlusion_tolerance, self.config.occlusion_tolerance), grid.shape[1])
            plan.update(slot_ok=slot_ok, ext=ext, n_slots=len(sp))
            parts.append((grid.reshape(-1, 3), 0.06, tol))
        else:
            plan["slot_ok"] = None
        return plan

    def _seen_apply(self, lay: MetricLayer, fo, view: View, members, mapped_idx, plan: dict, vis: list[np.ndarray]) -> None:
        """One group's negative evidence from the view's answers to ``_seen_queries``."""
        pts, cand, slot_ok = plan["pts"], plan["cand"], plan["slot_ok"]
        at = 0
        if cand is not None:
            seen = vis[at]
            at += 1
            cls = plan["classes"][cand]
            miss = self._expected_log_miss(seen, cls)
            lm = float(np.sum(miss))
            for i in members:
                self.particles[i].log_w += lm
            # a miss where a real object would have been detected: evidence it is not real
            false_rate = self.config.false_detection_rate * self._p_detect[cls] / self.config.p_detect
            lay.add_existence(np.nonzero(cand)[0], miss - np.log1p(-false_rate * seen))
        if slot_ok is not None:
            ext = plan["ext"]
            v = vis[at].reshape(plan["n_slots"], -1).mean(axis=1)
            rows = np.nonzero(slot_ok)[0]
            upd = self._expected_log_miss(v[:, None], mapped_idx[None, :])  # (slots, mapped classes)
            # a detection of class c inside the slot this frame: c did not escape detection there
            for k in range(fo.k):
                col = np.nonzero(mapped_idx == fo.cls[k])[0]
                if len(col):
                    d = np.abs(fo.z_map[k, :2][None] - pts[rows, :2])
                    upd[np.all(d <= ext[:, :2] / 2, axis=1), col[0]] = 0.0
            if self.config.view_sectors:
                sec = sector_of(view.cam_pos[:2], pts[rows, :2], self.config.view_sectors)
                ri, ci = np.ix_(rows, mapped_idx)
                si = sec[:, None]
                lay.slot_sector[ri, ci, si], upd = capped_add(lay.slot_sector[ri, ci, si], upd,
                                                              self._sector_cap(mapped_idx)[None, :])
            lay.slot_logmiss[np.ix_(rows, mapped_idx)] += upd

    def _hypothesis_negative_evidence(self, fo, view: View, mapped_idx, infos: list[dict]) -> None:
        """Hypotheses of mapped classes that should have been seen and were not: one visibility call
        for every particle's hypotheses together."""
        mapped = set(mapped_idx.tolist())
        owners: list[int] = []
        preds: list = []
        parts: list[np.ndarray] = []
        corr_of: dict[int, np.ndarray] = {}
        for i, p in enumerate(self.particles):
            used = infos[i].get("used_h", ())
            mine = [q for q in p.predicted if q.cls in mapped and q.id not in used]
            if not mine:
                continue
            lid = id(p.layer)
            if lid not in corr_of:
                pose = p.layer.past_pose(fo.stamp_ns, fo.odom) if fo.past else p.layer.pose_at(fo.odom)
                corr_of[lid] = np.zeros(3) if pose is None else inverse(compose(pose, inverse(fo.believed)))
            parts.append(apply_points(corr_of[lid], np.array([q.mean for q in mine])))
            preds += mine
            owners += [i] * len(mine)
        if not preds:
            return
        pts = np.concatenate(parts)
        half = np.array([max(min(q.size[:2]), 0.05) / 2 for q in preds])
        spreads = np.array([q.spread if q.spread is not None else (0.0, 0.0) for q in preds], dtype=float)
        grid = slot_points(pts, spreads)  # a hypothesis inside a box may be anywhere on its floor
        cfg = self.config
        tol = np.array([cfg.slot_occlusion_tolerance if q.relation == "inside" and q.spread is not None else cfg.occlusion_tolerance
                        for q in preds])
        vis = view.visibility(grid.reshape(-1, 3), np.repeat(half, grid.shape[1]),
                              tolerance=np.repeat(tol, grid.shape[1])).reshape(len(preds), -1).mean(axis=1)
        cls = np.array([q.cls for q in preds], dtype=int)
        miss = self._expected_log_miss(vis, cls)
        caps = self._sector_cap(cls)
        if cfg.view_sectors:  # a hypothesis in a seen container: its misses saturate per bearing as the slot's do
            secs = sector_of(view.cam_pos[:2], pts[:, :2], cfg.view_sectors)
            for k, q in enumerate(preds):
                if q.sector_miss is not None and miss[k] < 0:
                    q.sector_miss[secs[k]], d = capped_add(q.sector_miss[secs[k]], miss[k], float(caps[k]))
                    miss[k] = float(d)
        thr = math.log(self.config.refute_threshold)
        refuted = []
        for i, q, m in zip(owners, preds, miss):
            if m < 0:
                self.particles[i].log_w += float(m)
                q.logmiss += float(m)
                if q.logmiss < thr:
                    refuted.append((i, q.id))
        for i, pid in refuted:
            p = self.particles[i]
            if p.find(pid) is not None:
                p.remove(pid)  # refuted here: the annotation will be re-sampled elsewhere

    def _ensure_annotations(self) -> None:
        if not self.annotations:
            return
        event = self._next_event()
        for i, p in enumerate(self.particles):
            hyp.prune(p, self.annotations)
            # the particle's stream and the robot's heading only when it has a hypothesis to sample (most
            # frames none has): building a generator per particle per frame cost ~0.05 ms each
            if hyp.ensure(p, self.annotations, self.grid, self.config, partial(self.streams.rng, "hypothesis", *event, i),
                          partial(self._robot_yaw, i)):
                p.follow_parents(self.config.slot_sigma_xy)

    def _robot_yaw(self, i: int) -> float:
        return self.robot_pose(i).yaw

    def _next_event(self) -> tuple[int, int]:
        """(map frame, decision group within the frame): the first part of every decision's key."""
        if self._event_frame != self.frames:
            self._event_frame, self._event = self.frames, 0
        self._event += 1
        return self.frames, self._event

    def _normalize(self) -> None:
        lw = np.array([p.log_w for p in self.particles])
        lw = lw - logsumexp(lw)
        for p, v in zip(self.particles, lw):
            p.log_w = float(v)

    def _resample(self) -> None:
        """Systematic resampling; copies share their metric layer until they diverge.

        With ``redraw_unexplored`` a particle's copies keep its seen map and the hypotheses placed in
        seen objects, but drop those placed over unexplored space (and what hangs off them), which are
        drawn anew from the same proposal as every draw: such a hypothesis is one sample of a position
        anywhere in the unexplored space, and resampling would otherwise turn it into all of the belief
        (the policy then sends the robot across a yard to one random spot with probability 1). A
        hypothesis in a seen container is one of a few discrete choices the slot evidence already
        weighs; redrawing those too spread the belief over nearby containers and the robot dithered
        among them (docs/results.md, v9)."""
        n = len(self.particles)
        w = self.weights()
        pos = (self.streams.uniform("resample", *self._next_event()) + np.arange(n)) / n
        idx = np.minimum(np.searchsorted(np.cumsum(w), pos), n - 1)
        taken: set[int] = set()
        new = []
        redraw = False
        for i in idx:
            src = self.particles[int(i)]
            if int(i) not in taken:
                new.append(src)
            else:
                c = src.copy()
                if self.config.redraw_unexplored:
                    free = [q.id for q in c.predicted if q.parent is None]
                    for pid in free:
                        c.remove(pid)  # with what hangs off it: the ball in the new box
                    redraw = redraw or bool(free)
                new.append(c)
            taken.add(int(i))
        for p in new:
            p.log_w = -math.log(n)
        self.particles = new
        self.resamples += 1
        if redraw:
            self._ensure_annotations()
