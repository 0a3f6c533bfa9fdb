"""Which map points a frame should have seen: frustum, range, apparent size and depth occlusion.

Used for negative evidence (a hypothesized object that should have been seen and was not) and for the
explored-space grid behind the prior over unexplored free space.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..messages import Frame
from .config import MapConfig


class View:
    """The camera of one frame: map -> optical transform, intrinsics, depth image, sensing range."""

    def __init__(self, frame: Frame, cfg: MapConfig) -> None:
        m = frame.camera_pose.inverse().matrix()
        self.rot, self.trans = m[:3, :3], m[:3, 3]
        self.cam_pos = np.asarray(frame.camera_pose.translation, dtype=float)
        k = frame.intrinsics
        self.fx, self.fy, self.cx, self.cy, self.w, self.h = k.fx, k.fy, k.cx, k.cy, k.width, k.height
        depth = frame.depth
        self.depth: np.ndarray | None = None if depth is None else np.asarray(depth, dtype=np.float32)
        if self.depth is not None and self.depth.shape[:2] != (self.h, self.w):
            self.depth = None  # depth not aligned to these intrinsics: no occlusion reasoning
        self.cfg = cfg

    def visibility(self, pts: np.ndarray, half: np.ndarray | float, *, min_pixels: float | None = None,
                   tolerance: np.ndarray | float | None = None) -> np.ndarray:
        """For (N, 3) map points with radius ``half``: in [0, 1], how surely the camera saw each one.

        Zero outside the frustum or range, when too small on the image, or occluded (the depth image
        is closer than the point's front by more than the tolerance); falls off over the last fifth
        of the sensing range, and linearly from ``full_pixels`` down to ``min_pixels`` of apparent
        size, where detectors miss small objects.
        """
        return self.visibility_many([(pts, half, tolerance)], min_pixels=min_pixels)[0]

    def visibility_many(self, parts: Sequence[tuple[np.ndarray, np.ndarray | float, np.ndarray | float | None]], *,
                        min_pixels: float | None = None) -> list[np.ndarray]:
        """``visibility`` of several point sets, each ``(pts, half, tolerance)``, in one pass: the same
        numbers as one call per set (every step is per point; each set's camera transform is its own
        product, as a call of its own computes it), for the cost of one call."""
        cfg = self.cfg
        tol_default = cfg.occlusion_tolerance
        pts_l, pc_l, half_l, tol_l, sizes = [], [], [], [], []
        for pts, half, tolerance in parts:
            pts = np.asarray(pts, dtype=float).reshape(-1, 3)
            n = len(pts)
            sizes.append(n)
            if n == 0:
                continue
            pts_l.append(pts)
            pc_l.append(pts @ self.rot.T + self.trans)
            half_l.append(np.broadcast_to(np.asarray(half, dtype=float), (n,)))
            tol_l.append(np.broadcast_to(np.asarray(tol_default if tolerance is None else tolerance, dtype=float), (n,)))
        total = sum(sizes)
        out = np.zeros(total)
        if total:
            one = len(pts_l) == 1
            self._visibility(out, pts_l[0] if one else np.concatenate(pts_l), pc_l[0] if one else np.concatenate(pc_l),
                             half_l[0] if one else np.concatenate(half_l), tol_l[0] if one else np.concatenate(tol_l),
                             cfg.min_pixels if min_pixels is None else min_pixels)
        if len(sizes) == 1:
            return [out]
        ends = np.cumsum(sizes)
        return [out[e - n:e] for n, e in zip(sizes, ends)]

    def _visibility(self, out: np.ndarray, pts: np.ndarray, pc: np.ndarray, half: np.ndarray, tol: np.ndarray,
                    mp: float) -> None:
        cfg = self.cfg
        z = pc[:, 2]
        ok = z > 0.1
        zs = np.where(ok, z, 1.0)
        u = self.fx * pc[:, 0] / zs + self.cx
        v = self.fy * pc[:, 1] / zs + self.cy
        mg = cfg.image_margin
        ok &= (u >= mg) & (u < self.w - mg) & (v >= mg) & (v < self.h - mg)
        rng = np.linalg.norm(pts - self.cam_pos, axis=1)
        r = cfg.sensing_range
        ok &= rng <= r
        size_px = self.fx * 2.0 * half / zs
        if mp > 0:
            ok &= size_px >= mp
        idx = np.nonzero(ok)[0]
        if len(idx) and self.depth is not None:
            ui = np.clip(u[idx].astype(int), 1, self.w - 2)
            vi = np.clip(v[idx].astype(int), 1, self.h - 2)
            # the median of a 3x3 patch: one noisy or missing pixel does not decide occlusion
            patch = np.stack([self.depth[vi + dv, ui + du] for dv in (-1, 0, 1) for du in (-1, 0, 1)], axis=1)
            patch = np.where(patch > 0, patch, np.inf)  # no return: nothing in front
            d = np.median(patch, axis=1)
            occluded = d < z[idx] - half[idx] - tol[idx]
            idx = idx[~occluded]
        out[idx] = np.clip((r - rng[idx]) / (0.2 * r), 0.0, 1.0)
        if mp > 0 and cfg.full_pixels > mp:  # small on the image: a detector finds it less surely
            out[idx] *= np.clip((size_px[idx] - mp) / (cfg.full_pixels - mp), 0.0, 1.0)


class ExploredGrid:
    """A boolean grid over the world bounds: cells the camera has seen (in range, not occluded)."""

    def __init__(self, cfg: MapConfig) -> None:
        self.cfg = cfg
        xmin, ymin, xmax, ymax = cfg.bounds
        res = cfg.grid_resolution
        self.nx = max(1, int(np.ceil((xmax - xmin) / res)))
        self.ny = max(1, int(np.ceil((ymax - ymin) / res)))
        xs = xmin + (np.arange(self.nx) + 0.5) * res
        ys = ymin + (np.arange(self.ny) + 0.5) * res
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        self.centres = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, cfg.probe_height)])
        self.observed = np.zeros(gx.size, dtype=bool)
        self._walls: tuple[np.ndarray, tuple, float] | None = None  # the lidar's occupied cells, as last noted
        self._structure: Structure | None = None  # built from them when a hypothesis is first placed after
        self._room: np.ndarray | None = None  # metres from each cell centre to the structure
        self._open: np.ndarray | None = None  # cells an object could stand in (``OPEN_CLEARANCE_M`` from it)

    def copy(self) -> "ExploredGrid":
        g = ExploredGrid.__new__(ExploredGrid)
        g.__dict__.update(self.__dict__)
        g.observed = self.observed.copy()
        return g

    def mark(self, view: View) -> int:
        """Mark the cells this view saw; return how many were new."""
        near = np.nonzero(np.linalg.norm(self.centres[:, :2] - view.cam_pos[:2], axis=1) <= self.cfg.sensing_range)[0]
        if not len(near):
            return 0
        seen = near[view.visibility(self.centres[near], 0.0, min_pixels=0.0) > 0]
        new = int(np.count_nonzero(~self.observed[seen]))
        self.observed[seen] = True
        return new

    def mark_disc(self, xy, radius: float) -> int:
        """Mark the cells within ``radius`` of ``xy`` explored (the robot looked there); return how many were new."""
        cells = np.linalg.norm(self.centres[:, :2] - np.asarray(xy, dtype=float)[:2], axis=1) <= radius
        new = int(np.count_nonzero(cells & ~self.observed))
        self.observed[cells] = True
        return new

    def note_walls(self, walls: np.ndarray, bounds, resolution: float) -> None:
        """The lidar grid's occupied cells (``OccupancyGrid.walls``), noted after every scan; their
        ``Structure`` (walls and cabinets: no unseen object stands inside them, the camera never sees into
        them, so their cells leave the prior over unexplored space) is built only when it is next used."""
        self._walls = (walls, tuple(bounds), float(resolution))
        self._structure = self._room = self._open = None

    @property
    def structure(self) -> Structure | None:
        if self._structure is None and self._walls is not None:
            self._structure = Structure(*self._walls)
            self._room = self._structure.clearance_at(self.centres[:, :2])
            self._open = self._room >= OPEN_CLEARANCE_M
        return self._structure

    def unexplored_fraction(self) -> float:
        """The unexplored share of the cells an object could stand in (structure left out)."""
        if self.structure is None or self._open is None or not self._open.any():
            return float(1.0 - self.observed.mean())
        return float(np.count_nonzero(self._open & ~self.observed) / np.count_nonzero(self._open))

    def sample_unexplored(self, rng: np.random.Generator, avoid: np.ndarray | None = None, clearance: float = 0.4,
                          footprint: float = 0.0) -> np.ndarray:
        """A point (x, y) drawn uniformly over unexplored cells, away from ``avoid`` (N, 2) centres and,
        where the lidar's structure is known, at least ``footprint`` (the object's half width) from it.

        The documented prior for new hypothesized objects; when everything is explored it falls back
        to the whole bounds (language insists the object exists, so it is somewhere).
        """
        structure = self.structure
        room = self._room
        free = ~self.observed
        if room is not None:
            free &= room >= max(footprint, OPEN_CLEARANCE_M)
        cand = np.nonzero(free)[0]
        if not len(cand):
            cand = np.nonzero(~self.observed)[0]
        if not len(cand):
            cand = np.arange(len(self.observed))
        res = self.cfg.grid_resolution
        for _ in range(8):
            c = self.centres[cand[rng.integers(len(cand))], :2]
            p = c + rng.uniform(-res / 2, res / 2, size=2)
            if structure is not None and footprint > 0 and structure.clearance_at(p[None])[0] < footprint:
                continue
            if avoid is None or not len(avoid) or np.min(np.linalg.norm(avoid - p, axis=1)) >= clearance:
                return p
        return p


OPEN_CLEARANCE_M = 0.1  # a cell centre nearer the structure than this is part of it (lidar cells are ~0.1 m)
STRUCTURE_MIN_EXTENT_M = 1.2  # occupied lidar blobs longer than this are walls or cabinets, not containers


class Structure:
    """Walls and cabinets from the lidar grid (``OccupancyGrid.walls``): occupied blobs larger than any
    container, with what they enclose (a cabinet's inside, seen from around it), as a distance field."""

    def __init__(self, walls: np.ndarray, bounds, resolution: float) -> None:
        from scipy import ndimage

        self.bounds = tuple(float(b) for b in bounds)
        self.resolution = float(resolution)
        labels, _ = ndimage.label(walls, structure=np.ones((3, 3), dtype=bool))
        keep = np.zeros(walls.shape, dtype=bool)
        for k, sl in enumerate(ndimage.find_objects(labels), start=1):
            if sl is None:
                continue
            extent = max(sl[0].stop - sl[0].start, sl[1].stop - sl[1].start) * self.resolution
            if extent >= STRUCTURE_MIN_EXTENT_M:
                keep[sl] |= labels[sl] == k
        keep = ndimage.binary_fill_holes(ndimage.binary_closing(keep, iterations=1) | keep)
        self.mask = keep
        self.distance: np.ndarray = (np.asarray(ndimage.distance_transform_edt(~keep)) * self.resolution if keep.any()
                                     else np.full(walls.shape, np.inf))

    def clearance_at(self, xy: np.ndarray) -> np.ndarray:
        """Metres from each (N, 2) point to the nearest structure (0 inside it)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        h, w = int(self.distance.shape[0]), int(self.distance.shape[1])
        c = np.clip(((xy[:, 0] - self.bounds[0]) / self.resolution).astype(np.int64), 0, w - 1)
        r = np.clip(((xy[:, 1] - self.bounds[1]) / self.resolution).astype(np.int64), 0, h - 1)
        return self.distance[r, c]
