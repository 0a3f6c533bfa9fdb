"""RGB-D rendering of a world with Open3D's RaycastingScene (CPU).

The scene (floor, walls, obstacles, every object's mesh) is built once per world; each render casts
one ray per pixel. Depth and per-pixel object ids come straight from the ray casts, so occlusion
(a ball inside an open box seen from far and low) follows from the geometry. Colour is the hit
material's two colours mixed by a procedural pattern in object-local metres, times Lambert
shading and a global lighting factor, plus sensor noise. Everything runs as whole-image numpy
operations: no Python loop over pixels.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import open3d as o3d

from ..messages import CameraIntrinsics
from ..transforms import Transform, quat_to_matrix
from .camera import default_intrinsics
from .shapes import (BAND, CHECK, DOTS, GRAIN, HSTRIPE, NOISE, PLAIN, RIBS, RINGS, STATIC_MATERIALS, VSTRIPE,
                     Material, MaterialTable, Mesh, box, class_mesh)
from .world import CONTAINER_WALL, WorldSpec

INVALID = o3d.t.geometry.RaycastingScene.INVALID_ID
if INVALID != 2**32 - 1:  # render() reads ids as int32 and relies on INVALID being -1 there
    raise ImportError(f"open3d RaycastingScene.INVALID_ID is {INVALID}, expected 2**32 - 1; toolkit/sim/render.py needs updating")
LIGHT_DIR = (np.array([0.35, 0.25, 1.0]) / np.linalg.norm([0.35, 0.25, 1.0])).astype(np.float32)
PATTERN_OFFSET = np.float32(0.0037)
AMBIENT = 0.42
BACKGROUND = {"indoor": (0.18, 0.18, 0.19), "outdoor": (0.62, 0.74, 0.90)}
RGB_NOISE_SIGMA = 3.0  # uint8 levels
DROPOUT_Z = 2.878  # a standard normal exceeds this with probability 0.002: depth pixels with no return
NOISE_BANK = 1 << 21  # pre-drawn standard normals; each use takes a slice at a random offset


def depth_sigma(z: np.ndarray | float) -> np.ndarray | float:
    """Depth noise standard deviation in metres: D435-like, growing with the square of the range."""
    return 0.001 + 0.002 * np.square(z)


@dataclass
class RenderResult:
    rgb: np.ndarray  # (H, W, 3) uint8, RGB order
    depth: np.ndarray  # (H, W) float32 metres along the optical axis, 0 = no return
    object_ids: np.ndarray  # (H, W) int32 index into world.objects, -1 for none
    boxes: dict[str, tuple[int, int, int, int]] = field(default_factory=dict)  # id -> x0, y0, x1, y1 (x1, y1 exclusive)
    visible_pixels: dict[str, int] = field(default_factory=dict)  # id -> pixel count


def object_rotation(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _hash01(ix: np.ndarray, iy: np.ndarray, iz: np.ndarray) -> np.ndarray:
    h = (ix * np.int32(73856093)) ^ (iy * np.int32(19349663)) ^ (iz * np.int32(83492791))
    h = (h ^ (h >> 13)) * np.int32(1274126177)
    return ((h ^ (h >> 16)) & 1023).astype(np.float32) * np.float32(1.0 / 1023.0)


_SHIFT = np.float32(4096.0)  # keeps cell indices positive so int truncation is floor


def _cells(v: np.ndarray, s: np.ndarray) -> np.ndarray:
    return (v / s + _SHIFT).astype(np.int32)


def _pattern(kind: int, x: np.ndarray, y: np.ndarray, z: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Mix factor in [0, 1] for pattern ``kind`` at local coordinates x, y, z (N,) with scales ``s`` (N,)."""
    if kind == PLAIN:
        return np.zeros(len(x), np.float32)
    if kind == HSTRIPE:
        return (_cells(z, s) & 1).astype(np.float32)
    if kind == VSTRIPE:
        return (_cells(x + y, s) & 1).astype(np.float32)
    if kind == CHECK:
        return ((_cells(x, s) + _cells(y, s) + _cells(z, s)) & 1).astype(np.float32)
    if kind == DOTS:
        qx, qy, qz = x / s, y / s, z / s
        qx -= np.rint(qx)
        qy -= np.rint(qy)
        qz -= np.rint(qz)
        return (qx * qx + qy * qy + qz * qz < 0.1024).astype(np.float32)
    if kind == NOISE:
        return _hash01(_cells(x, s), _cells(y, s), _cells(z, s))
    if kind == BAND:
        return (np.abs(z) < s).astype(np.float32)
    if kind == GRAIN:
        return (0.5 + 0.5 * np.sin(np.float32(2 * np.pi) * (x + y + 0.25 * s * np.sin(40.0 * z)) / s)).astype(np.float32)
    if kind == RINGS:
        return (_cells(np.hypot(x, y), s) & 1).astype(np.float32)
    if kind == RIBS:
        f = z / s + _SHIFT
        return (f - f.astype(np.int32) < 0.15).astype(np.float32)
    raise ValueError(kind)


class SceneModel:
    """The ray-casting scene of a world plus per-geometry and per-triangle lookup tables; built once,
    shared by the camera renderer and the lidar."""

    def __init__(self, world: WorldSpec, looks: Mapping[str, Material] | None = None) -> None:
        """``looks`` replaces static materials by key: ``floor``, ``wall``, ``obstacle`` or an obstacle's
        id (the detectors' domain randomization and hand-written test looks); default: STATIC_MATERIALS."""
        self.world = world
        looks = dict(looks or {})
        mats = MaterialTable()
        scene = o3d.t.geometry.RaycastingScene()
        geom_object: list[int] = []
        geom_yaw: list[float] = []
        geom_center: list[np.ndarray] = []
        tri_offsets: list[int] = []
        tri_mats: list[np.ndarray] = []
        total = 0

        def add(mesh: Mesh, obj_index: int, yaw: float, center) -> None:
            nonlocal total
            gid = scene.add_triangles(o3d.core.Tensor(mesh.vertices.astype(np.float32)),
                                      o3d.core.Tensor(mesh.triangles.astype(np.uint32)))
            assert gid == len(geom_object)
            geom_object.append(obj_index)
            geom_yaw.append(yaw)
            geom_center.append(np.asarray(center, float))
            tri_offsets.append(total)
            tri_mats.append(mesh.tri_material)
            total += len(mesh.triangles)

        xmin, ymin, xmax, ymax = world.bounds
        margin = 2.0 if world.environment == "indoor" else 40.0
        floor_mat = mats.id(looks.get("floor", STATIC_MATERIALS[f"floor_{world.environment}"]))
        floor = box(((xmin + xmax) / 2, (ymin + ymax) / 2, -0.05), (xmax - xmin + 2 * margin, ymax - ymin + 2 * margin, 0.1), floor_mat)
        add(floor, -1, 0.0, (0.0, 0.0, 0.0))
        wall_mat = mats.id(looks.get("wall", STATIC_MATERIALS["wall"]))
        obst_mat = mats.id(looks.get("obstacle", STATIC_MATERIALS[f"obstacle_{world.environment}"]))
        for ob in world.obstacles:
            center = (ob.x, ob.y, ob.size[2] / 2)
            mat = mats.id(looks[ob.id]) if ob.id in looks else (wall_mat if ob.kind == "wall" else obst_mat)
            mesh = box((0, 0, 0), ob.size, mat).transformed(object_rotation(ob.yaw), center)
            add(mesh, -1, ob.yaw, center)
        for i, o in enumerate(world.objects):
            mesh = class_mesh(o.class_name, o.size, o.variant, mats, CONTAINER_WALL).transformed(object_rotation(o.yaw), o.position)
            add(mesh, i, o.yaw, o.position)

        self.scene = scene
        # the first cast builds the BVH; doing it here means later casts only read the scene, so the
        # camera (in the recorder's render thread) and the lidar may cast at the same time
        scene.cast_rays(o3d.core.Tensor(np.zeros((1, 6), np.float32)))
        self.materials = mats.rows
        self.n_geom = len(geom_object)
        self.geom_object = np.array(geom_object + [-1], np.int32)  # last slot: no hit
        self.geom_cos = np.cos(geom_yaw + [0.0]).astype(np.float32)
        self.geom_sin = np.sin(geom_yaw + [0.0]).astype(np.float32)
        self.geom_center = np.array(geom_center + [np.zeros(3)], np.float32)
        self.tri_offset = np.array(tri_offsets + [0], np.int64)
        self.tri_mat = np.concatenate(tri_mats).astype(np.int32)
        self.mat_a = np.array([m.a for m in mats.rows], np.float32)
        self.mat_d = np.array([m.b for m in mats.rows], np.float32) - self.mat_a
        self.mat_kind = np.array([m.pattern for m in mats.rows], np.int32)
        self.mat_scale = np.array([m.scale for m in mats.rows], np.float32)
        # Per-triangle lookups over the whole scene, with one extra slot (index n_tri) for "no hit".
        # Ray-cast ids are uint32 with INVALID = 2**32 - 1, i.e. -1 as int32: the geometry tables' last
        # slot is the no-hit slot already, and tri_start[-1] + (-1) lands on the triangle no-hit slot.
        n_tri = len(self.tri_mat)
        self.tri_start = np.array(tri_offsets + [n_tri + 1], np.int32)
        tri_mat_x = np.r_[self.tri_mat, 0]
        self.tri_kind = np.r_[self.mat_kind[self.tri_mat], PLAIN].astype(np.int32)
        self.tri_kind8 = self.tri_kind.astype(np.int8)
        self.tri_scale = np.r_[self.mat_scale[self.tri_mat], 1.0].astype(np.float32)
        self.tri_a = np.ascontiguousarray(self.mat_a[tri_mat_x])
        self.tri_d = np.ascontiguousarray(self.mat_d[tri_mat_x])
        self.tri_a[n_tri] = 0.0
        self.tri_d[n_tri] = 0.0
        self.tri_object = np.r_[np.repeat(self.geom_object[:-1], np.diff(tri_offsets + [n_tri])), -1].astype(np.int32)

    def cast(self, rays: np.ndarray) -> dict[str, np.ndarray]:
        """Cast (N, 6) float32 rays (origin, direction) in the map frame; numpy results."""
        ans = self.scene.cast_rays(o3d.core.Tensor.from_numpy(np.ascontiguousarray(rays, np.float32)))
        return {k: v.numpy() for k, v in ans.items()}

    def cast_t(self, rays: np.ndarray) -> np.ndarray:
        """Hit distances (N,) float32 (inf for no hit) of (N, 6) float32 rays."""
        return self.scene.cast_rays(o3d.core.Tensor.from_numpy(np.ascontiguousarray(rays, np.float32)))["t_hit"].numpy()


class Renderer:
    """Renders ``world`` through a pinhole camera; build once, call ``render`` per frame.

    One thread at a time per Renderer (it keeps scratch buffers and a generator); the scene model may be
    shared between threads."""

    def __init__(self, world: WorldSpec, intrinsics: CameraIntrinsics | None = None, *, seed: int = 0,
                 noise: bool = True, max_range: float | None = None, model: SceneModel | None = None) -> None:
        self.world = world
        self.intrinsics = intrinsics or default_intrinsics()
        self.noise = noise
        self.max_range = float(world.sensing_range if max_range is None else max_range)
        self.rng = np.random.default_rng(seed)
        # drawing ~300k normals per frame costs more than the ray casts; slices of one seeded bank
        # at random offsets give independent-looking noise per frame for the price of one integer
        self._bank = self.rng.standard_normal(NOISE_BANK, dtype=np.float32) if noise else None
        # the same bank times the RGB sigma (the same float32 products a per-frame multiply would give)
        self._bank_rgb = self._bank * np.float32(RGB_NOISE_SIGMA) if noise else None
        self.background = np.array(BACKGROUND[world.environment], np.float32)
        self.use_model(model if model is not None else SceneModel(world))
        k = self.intrinsics
        u, v = np.meshgrid(np.arange(k.width) + 0.5, np.arange(k.height) + 0.5)
        # unnormalized directions with unit optical-axis component: t_hit is then the depth itself
        self._dirs_cam = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u)], -1).reshape(-1, 3).astype(np.float32)
        self._inv_dir_norm = (1.0 / np.linalg.norm(self._dirs_cam, axis=1)).astype(np.float32)
        self._dcx = np.ascontiguousarray(self._dirs_cam[:, 0])
        self._dcy = np.ascontiguousarray(self._dirs_cam[:, 1])
        self._rays = np.empty((k.height * k.width, 6), np.float32)
        n_px = k.height * k.width
        # float32 scratch reused every frame (the arrays a RenderResult hands out are always fresh)
        self._f = [np.empty(n_px, np.float32) for _ in range(6)]

    def use_model(self, model: SceneModel) -> None:
        """Render ``model``'s scene from now on (the world changed: an object was taken); the noise
        generator goes on as it was."""
        self.model = m = model
        self.world = model.world
        self.scene = m.scene
        self._n_geom, self._geom_object, self._geom_cos, self._geom_sin = m.n_geom, m.geom_object, m.geom_cos, m.geom_sin
        self._geom_center, self._tri_offset, self._tri_mat = m.geom_center, m.tri_offset, m.tri_mat
        self._mat_a, self._mat_d, self._mat_kind, self._mat_scale = m.mat_a, m.mat_d, m.mat_kind, m.mat_scale
        self._gcx, self._gcy, self._gcz = (np.ascontiguousarray(m.geom_center[:, j]) for j in range(3))

    def _normals(self, n: int, bank: np.ndarray | None = None) -> np.ndarray:
        start = int(self.rng.integers(0, NOISE_BANK - n))
        return (self._bank if bank is None else bank)[start : start + n]

    # --- rendering ------------------------------------------------------------------------------
    def render(self, camera_pose: Transform, *, lighting: float = 1.0) -> RenderResult:
        """Render the view of the optical frame at ``camera_pose`` (map <- camera optical)."""
        k = self.intrinsics
        h, w = k.height, k.width
        m = self.model
        f = self._f
        rot = quat_to_matrix(camera_pose.rotation)
        origin = np.asarray(camera_pose.translation, float)
        # Element-wise on 1-D columns rather than BLAS: a threaded matmul of (N, 3) by (3, 3) costs ten
        # times more CPU here than these few passes (it fights Open3D's threads and other processes).
        # Filling the (N, 6) ray buffer column by column avoids a slow broadcast into a strided block.
        dx, dy = self._dcx, self._dcy
        rays = self._rays
        dw = []
        for j in range(3):
            d = np.multiply(dy, np.float32(rot[j, 1]), out=f[j])
            d += np.float32(rot[j, 2])
            d += dx * np.float32(rot[j, 0])
            dw.append(d)
            rays[:, j].fill(origin[j])
            rays[:, 3 + j] = d
        ans = self.scene.cast_rays(o3d.core.Tensor.from_numpy(rays))
        t = ans["t_hit"].numpy()
        # INVALID_ID reads as -1 in int32: the geometry tables' last slot is "no hit", and
        # tri_start[-1] + (-1) is the triangle tables' no-hit slot; intp once, so every gather is cheap
        gid = ans["geometry_ids"].numpy().view(np.int32).astype(np.intp)
        tri = ans["primitive_ids"].numpy().view(np.int32).astype(np.intp)
        tri += np.take(m.tri_start, gid)
        normals = ans["primitive_normals"].numpy()

        miss = np.flatnonzero(gid < 0)
        obj = np.take(m.tri_object, tri)

        # colour, over the whole image at once (misses get t = 0 and the background afterwards)
        tz = t.copy()
        tz[miss] = 0.0
        kinds = np.take(m.tri_kind8, tri)
        per_kind = np.bincount(kinds, minlength=PLAIN + 1)
        mix = np.zeros(len(tri), np.float32)
        if per_kind.sum() > per_kind[PLAIN]:
            # object-local metres (rotations are yaw only); a small offset keeps faces off pattern edges
            rx = np.multiply(dw[0], tz, out=f[3])
            rx += np.float32(origin[0]) + PATTERN_OFFSET
            rx -= np.take(self._gcx, gid)
            ry = np.multiply(dw[1], tz, out=f[4])
            ry += np.float32(origin[1]) + PATTERN_OFFSET
            ry -= np.take(self._gcy, gid)
            lz = np.multiply(dw[2], tz, out=f[5])
            lz += np.float32(origin[2]) + PATTERN_OFFSET
            lz -= np.take(self._gcz, gid)
            c, s = np.take(self._geom_cos, gid), np.take(self._geom_sin, gid)
            lx = c * rx
            lx += s * ry
            ly = np.multiply(c, ry, out=c)
            ly -= np.multiply(s, rx, out=s)
            # pixels grouped by pattern kind with one stable (radix) sort of int8 kinds, rather than
            # one full-image comparison per kind
            order = np.argsort(kinds, kind="stable")
            ends = np.cumsum(per_kind)
            for kind in np.flatnonzero(per_kind):
                if kind == PLAIN:
                    continue
                sel = order[ends[kind] - per_kind[kind] : ends[kind]]
                mix[sel] = _pattern(int(kind), lx[sel], ly[sel], lz[sel], np.take(m.tri_scale, np.take(tri, sel)))
        albedo = np.take(m.tri_d, tri, axis=0)
        albedo *= mix[:, None]
        albedo += np.take(m.tri_a, tri, axis=0)
        nx, ny, nz = normals[:, 0], normals[:, 1], normals[:, 2]
        facing = nx * dw[0]
        facing += ny * dw[1]
        facing += nz * dw[2]
        # shade the side the camera sees: flip normals that point away from it
        ndotl = normals @ LIGHT_DIR
        ndotl *= -np.sign(facing)
        np.clip(ndotl, 0, 1, out=ndotl)
        ndotl *= (1 - AMBIENT) * 0.8
        shade = np.abs(facing, out=facing)
        shade *= self._inv_dir_norm
        shade *= 0.2
        shade += ndotl
        shade += AMBIENT
        gain = np.float32(255.0 * lighting * ((1.0 + self.rng.normal(0.0, 0.02)) if self.noise else 1.0))
        shade *= gain
        albedo *= shade[:, None]
        col = albedo
        if len(miss):
            col[miss] = self.background * (255.0 * lighting)
        if self.noise:
            col += self._normals(col.size, self._bank_rgb).reshape(col.shape)
        np.clip(col, 0, 255, out=col)
        rgb = col.astype(np.uint8).reshape(h, w, 3)

        # depth: t is already the z-depth; noise grows with range; range cut-off
        depth = tz
        if self.noise:
            depth = depth + self._normals(depth.size) * depth_sigma(depth)
            depth[self._normals(depth.size) > DROPOUT_Z] = 0.0
            np.maximum(depth, 0.0, out=depth)
        depth[depth > self.max_range] = 0.0
        depth[miss] = 0.0
        depth = depth.reshape(h, w)

        ids = obj.reshape(h, w)
        boxes, counts = self._boxes(ids)
        return RenderResult(rgb, depth, ids, boxes, counts)

    def _boxes(self, ids: np.ndarray) -> tuple[dict[str, tuple[int, int, int, int]], dict[str, int]]:
        """2D boxes and pixel counts of every object with at least one visible pixel."""
        n = len(self.world.objects)
        if n == 0:
            return {}, {}
        h, w = ids.shape
        flat = ids.ravel()
        px = np.flatnonzero(flat >= 0)  # objects cover a small part of most views: work on those pixels only
        o = np.take(flat, px)
        counts = np.bincount(o, minlength=n)
        rows = px // w
        cols = px - rows * w
        per_row = np.bincount(o * h + rows, minlength=n * h).reshape(n, h) > 0
        per_col = np.bincount(o * w + cols, minlength=n * w).reshape(n, w) > 0
        boxes: dict[str, tuple[int, int, int, int]] = {}
        vis: dict[str, int] = {}
        for i in np.flatnonzero(counts):
            r = np.flatnonzero(per_row[i])
            c = np.flatnonzero(per_col[i])
            oid = self.world.objects[i].id
            boxes[oid] = (int(c[0]), int(r[0]), int(c[-1]) + 1, int(r[-1]) + 1)
            vis[oid] = int(counts[i])
        return boxes, vis
