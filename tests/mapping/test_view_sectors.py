"""Slot misses saturate per viewing bearing; new objects are hypothesized clear of the lidar's structure."""

import math

import numpy as np
import pytest

from toolkit.classes import CLASS_NAMES
from toolkit.errors import ConfigError
from toolkit.mapping import MapConfig, SemanticMap
from toolkit.mapping.sectors import capped_add, sector_of
from toolkit.mapping.visibility import ExploredGrid, Structure

from maphelpers import make_frame, make_obs

BALL = CLASS_NAMES.index("ball")
BOX_AT = (2.0, 0.0, 0.15)


def test_sector_of_and_capped_add():
    pts = np.array([[0.0, 0.0]] * 4)
    cams = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.01), (0.0, -1.0)]
    secs = [int(sector_of(c, pts[:1], 8)[0]) for c in cams]
    assert len(set(secs)) == 4  # four bearings, four sectors
    state = np.zeros(3)
    total = np.zeros(3)
    for _ in range(10):
        state, d = capped_add(state, np.full(3, -0.7), -1.9)
        total += d
    assert np.allclose(state, -1.9) and np.allclose(total, -1.9)  # ten misses from one side: one look's worth
    state, d = capped_add(np.full(1, -2.5), np.full(1, -0.5), -1.9)  # beyond the cap already (a give-up): no change
    assert d[0] == 0.0 and state[0] == -2.5


def _box_map(**cfg) -> tuple[SemanticMap, int]:
    m = SemanticMap(MapConfig(particles=1, bounds=(-5, -5, 5, 5), **cfg), np.random.default_rng(0))
    box = make_obs("box", BOX_AT, extent=(0.5, 0.4, 0.3))
    m.observe(make_frame(0.0, 0.0, 0.0, 0), [box], {"box", "ball"})
    lay = m.particles[0].layer
    assert lay.size == 1
    return m, 0


def _look(m: SemanticMap, pose, frames: int, t0: int) -> None:
    for k in range(frames):
        m.observe(make_frame(*pose, (t0 + k) * 10**8), [make_obs("box", BOX_AT, extent=(0.5, 0.4, 0.3))], {"box", "ball"})


def test_a_box_missed_from_one_side_keeps_its_chance_until_seen_from_another():
    m, j = _box_map()
    cap = math.log1p(-m.config.p_detect)
    _look(m, (0.0, 0.0, 0.0), 8, 1)  # from the west, nine frames in all
    west = m.particles[0].layer.slot_logmiss[j, BALL]
    assert cap * 1.01 <= west < 0.5 * cap  # about one confident look, not nine
    _look(m, (2.0, -1.5, math.pi / 2), 6, 20)  # from the south: a new bearing counts in full
    both = m.particles[0].layer.slot_logmiss[j, BALL]
    assert both < west + 0.5 * cap
    assert both >= 2 * cap * 1.01 + cap  # at most a look per sector (the turn may touch a neighbouring one)


def test_without_sectors_every_frame_is_a_look():
    m, j = _box_map(view_sectors=0)
    cap = math.log1p(-m.config.p_detect)
    _look(m, (0.0, 0.0, 0.0), 8, 1)
    assert m.particles[0].layer.slot_logmiss[j, BALL] < 4 * cap


def test_bad_sector_config_is_refused():
    with pytest.raises(ConfigError, match="view_sectors"):
        MapConfig(view_sectors=-1)
    with pytest.raises(ConfigError, match="sector_looks"):
        MapConfig(sector_looks=0.0)


def _walls(res: float = 0.1) -> np.ndarray:
    """A 10 x 10 m lidar grid: a wall along y = 5 m, a closed cabinet outline, a box-sized blob."""
    w = np.zeros((100, 100), dtype=bool)
    w[50, 10:90] = True  # a 8-m wall (rows are y)
    w[20, 20:32] = w[26, 20:32] = True  # a 1.2 x 0.7 m cabinet seen from every side
    w[20:27, 20] = w[20:27, 31] = True
    w[75:78, 70:74] = True  # 0.3 x 0.4 m: an unseen box the lidar grazed, not structure
    return w


def test_structure_keeps_walls_and_cabinets_with_their_inside_not_small_blobs():
    s = Structure(_walls(), (0.0, 0.0, 10.0, 10.0), 0.1)
    assert s.mask[50, 40] and s.mask[23, 25]  # the wall, the cabinet's inside
    assert not s.mask[76, 72]  # the box-sized blob
    assert s.clearance_at(np.array([[4.05, 5.05]]))[0] == 0.0
    assert abs(s.clearance_at(np.array([[4.05, 6.05]]))[0] - 1.0) < 1e-9


def test_new_objects_are_hypothesized_clear_of_structure():
    g = ExploredGrid(MapConfig(bounds=(0.0, 0.0, 10.0, 10.0)))
    before = g.unexplored_fraction()
    g.note_walls(_walls(), (0.0, 0.0, 10.0, 10.0), 0.1)
    s = g.structure
    assert s is not None
    assert before == 1.0 and g.unexplored_fraction() == 1.0
    g.observed[:] = True
    inside = s.clearance_at(g.centres[:, :2]) < 0.1
    g.observed[inside] = False  # only the structure's own cells are left unexplored
    assert g.unexplored_fraction() == 0.0  # ... and they are not space an object could stand in
    g.observed[:] = False
    rng = np.random.default_rng(1)
    pts = np.array([g.sample_unexplored(rng, footprint=0.2) for _ in range(300)])
    assert np.all(s.clearance_at(pts) >= 0.2)
