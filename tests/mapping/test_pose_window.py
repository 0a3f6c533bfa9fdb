"""``pose_window``: a layer's pose graph stays bounded over a long run and its estimates stay right."""

import gc
import math

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import X

from toolkit.config import RunConfig
from toolkit.errors import ConfigError
from toolkit.live.memory import heap_stats
from toolkit.mapping import MapConfig, SemanticMap
from toolkit.mapping.keys import Assoc
from toolkit.mapping.metric import FrameObservations, MetricLayer
from toolkit.transforms import Transform

from maphelpers import make_frame, make_obs

BOXES = np.array([[3.0, 0.0, 0.17], [0.0, 3.0, 0.17], [-3.0, 0.0, 0.17], [0.0, -3.0, 0.17]])


def circle_run(cfg: MapConfig, frames: int, seed: int = 0):
    """The robot drives a circle of radius 1.5 m among four boxes; odometry reports 95 % of the motion.
    Yields the map after each frame."""
    m = SemanticMap(cfg, np.random.default_rng(seed))
    rng = np.random.default_rng(seed + 1)
    for t in range(frames):
        a = 0.05 * t
        true = np.array([1.5 * math.cos(a), 1.5 * math.sin(a), a + math.pi / 2])
        odom = np.array([1.5 * math.cos(0.95 * a), 1.5 * math.sin(0.95 * a), 0.95 * a + math.pi / 2])
        f = make_frame(*odom, t * 10**8)
        obs = []
        for b in BOXES:  # the lifter puts a box seen from the true pose into the odometry's map
            d = b[:2] - true[:2]
            if np.hypot(*d) > 4.0:
                continue
            c, s = math.cos(true[2]), math.sin(true[2])
            rel = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
            co, so = math.cos(odom[2]), math.sin(odom[2])
            z = np.array([odom[0] + co * rel[0] - so * rel[1], odom[1] + so * rel[0] + co * rel[1], b[2]])
            obs.append(make_obs("box", z + rng.normal(0, 0.01, 3), sigma=0.02))
        m.predict(Transform.from_xy_yaw(*odom), f.stamp_ns)
        m.observe(f, obs, {"box"})
        yield m, true


def _layers(m: SemanticMap) -> list[MetricLayer]:
    return list({id(p.layer): p.layer for p in m.particles}.values())


def test_the_window_bounds_every_layer_and_keeps_the_estimates():
    window, frames = 16, 160
    cfg = MapConfig(particles=3, bounds=(-5, -5, 5, 5), pose_window=window)
    biggest, factors, values = 0, 0, 0
    for m, true in circle_run(cfg, frames):
        for lay in _layers(m):
            biggest = max(biggest, len(lay.node_ids))
            factors = max(factors, lay.isam.getFactorsUnsafe().size())
            values = max(values, lay.isam.calculateEstimate().size())
    bounded, true_end = m, true
    for unbounded, _ in circle_run(cfg.replace(pose_window=0), frames):
        pass
    # one layer is bounded per frame (at the next frame's start), so a layer may wait a frame per other
    # layer over the window, and has this frame's node on top
    assert biggest <= window + cfg.particles + 1
    assert all(lay.marginalized > 0 for lay in _layers(bounded))
    assert bounded.marginalized >= frames - window  # the map's count of poses marginalized (all layers)
    # the graph: pose nodes, their odometry and detection factors, 4 landmarks and one marginal factor
    assert values <= window + cfg.particles + 1 + len(BOXES)
    assert factors <= 6 * (window + cfg.particles + 1) + len(BOXES) + 1
    assert max(len(lay.node_ids) for lay in _layers(unbounded)) == frames  # without it: a node a frame
    assert unbounded.particles[0].layer.isam.getFactorsUnsafe().size() > 3 * factors
    # the same map: every box found once, near where it is, and within a centimetre of the unbounded map's
    seen = [np.array([o.position for o in m.best().objects if not o.is_predicted]) for m in (bounded, unbounded)]
    assert len(seen[0]) == len(seen[1]) == len(BOXES)
    assert max(np.min(np.linalg.norm(seen[0] - b, axis=1)) for b in BOXES) < 0.15
    assert max(np.min(np.linalg.norm(seen[1] - p, axis=1)) for p in seen[0]) < 0.01
    # the robot: where the unbounded map puts it, and nearer the truth than the odometry (0.6 m off by now)
    pb = np.asarray(bounded.robot_pose(0).translation[:2])
    assert np.linalg.norm(pb - np.asarray(unbounded.robot_pose(0).translation[:2])) < 0.01
    a = 0.95 * 0.05 * (frames - 1)
    odom_err = np.linalg.norm(true_end[:2] - 1.5 * np.array([math.cos(a), math.sin(a)]))
    assert np.linalg.norm(pb - true_end[:2]) < 0.2 < odom_err
    covs = [lay.cov[j, :2, :2] for lay in _layers(bounded) for j in range(lay.size)]
    assert all(np.all(np.linalg.eigvalsh(c) > 0) for c in covs)


def _layer_frames(n: int, start: int = 0):
    """FrameObservations of a robot on a circle seeing landmark j at (3 cos j, 3 sin j) while in range."""
    lm = np.array([[3 * math.cos(j), 3 * math.sin(j)] for j in range(6)])
    for t in range(start, start + n):
        a = 0.02 * t
        pose = np.array([1.0 * math.cos(a), 1.0 * math.sin(a), a])
        js = [j for j in range(6) if np.hypot(*(lm[j] - pose[:2])) < 3.5]
        obs = [make_obs("box", (*lm[j], 0.17), sigma=0.02) for j in js]
        yield FrameObservations(t * 10**8, pose, pose, obs), js, lm


def _apply(lay: MetricLayer, fo, js, ids: dict) -> None:
    entries = tuple((k, Assoc.LANDMARK, ids[j]) if j in ids else (k, Assoc.NEW) for k, j in enumerate(js))
    for j, i in zip(js, lay.apply(fo, entries)):
        ids[j] = i
    if lay.over_window():
        lay.bound_poses()


def test_a_copy_of_a_bounded_layer_goes_its_own_way_and_past_frames_link_to_kept_nodes():
    lay = MetricLayer(MapConfig(pose_window=10))
    ids: dict = {}
    for fo, js, lm in _layer_frames(40):
        _apply(lay, fo, js, ids)
    assert lay.marginalized >= 30 and len(lay.node_ids) <= 10
    twin = lay.copy()  # gtsam.ISAM2(other) with the marginal factor in it
    twin_ids = dict(ids)
    for fo, js, lm in _layer_frames(30, start=40):
        _apply(lay, fo, js, ids)
    assert len(twin.node_ids) <= 10 and twin.node_ids[-1] == 39 and lay.node_ids[-1] == 69
    for fo, js, _ in _layer_frames(5, start=40):
        _apply(twin, fo, js, twin_ids)
    for layer, table in ((lay, ids), (twin, twin_ids)):
        err = max(np.hypot(*(layer.mean[table[j], :2] - lm[j])) for j in table)
        assert err < 0.05
    # a re-analysed frame older than every kept node: it links to the nearest kept one, the live node stays
    live = lay.live
    fo, js, _ = next(_layer_frames(1, start=3))
    fo.past = True
    _apply(lay, fo, js, ids)
    assert lay.live == live and lay.node_stamps[-1] == 3 * 10**8
    est = lay.isam.calculateEstimatePose2(X(lay.node_ids[-1]))
    assert np.hypot(est.x() - math.cos(0.06), est.y() - math.sin(0.06)) < 0.05


def _memory_mb() -> float:
    """The bytes the C allocator has handed out (glibc), else the resident size. RSS also holds the
    allocator's free pool, whose size depends on what ran before in the process: measured so, this test
    failed once in a full run and passed alone."""
    gc.collect()
    heap = heap_stats()
    if heap:
        return heap["heap_in_use_mb"]
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 1e6


def _growth_mb(window: int, frames: int = 1200) -> float:
    lay = MetricLayer(MapConfig(pose_window=window))
    ids: dict = {}
    for t, (fo, js, _) in enumerate(_layer_frames(frames)):
        _apply(lay, fo, js, ids)
        if t == 299:
            base = _memory_mb()
    if window:
        assert len(lay.node_ids) <= window and lay.isam.getFactorsUnsafe().size() < 400
    return _memory_mb() - base


def test_memory_stays_flat_with_the_window():
    """1,200 frames with the window: the process's memory after the first 300 does not grow (without it
    each pose node holds about 12 KB of native memory: some 11 MB over these 900 frames)."""
    assert _growth_mb(60) < 3.0


def test_the_window_is_off_by_default_and_checked():
    assert RunConfig().pose_window == 0 and MapConfig().pose_window == 0
    for bad in (1, 3, -1):
        with pytest.raises(ConfigError):
            RunConfig(pose_window=bad)
        with pytest.raises(ConfigError):
            MapConfig(pose_window=bad)
    lay, ids = MetricLayer(MapConfig()), {}
    for fo, js, _ in _layer_frames(30):
        _apply(lay, fo, js, ids)
    assert not lay.over_window() and len(lay.node_ids) == 30 and lay.marginalized == 0
    assert isinstance(lay.isam, gtsam.ISAM2)
