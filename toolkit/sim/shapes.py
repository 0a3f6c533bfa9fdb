"""Per-class triangle meshes and materials for the renderer.

Every class has its own shape (built from a few primitives, in the object's local frame: origin at
the centre of its bounding box, x along ``size[0]``, z up), and every part has a material: two
colours mixed by a procedural pattern evaluated in object-local metres. The four colour variants
of a class stay within the class's look (a different paint, the same shape and pattern), so a
detector learns the shape and texture rather than one exact colour.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Pattern kinds evaluated by the renderer; see ``render._pattern``.
PLAIN, HSTRIPE, CHECK, VSTRIPE, DOTS, NOISE, BAND, GRAIN, RINGS, RIBS = range(10)


@dataclass(frozen=True)
class Material:
    a: tuple[float, float, float]  # base colour, linear 0..1
    b: tuple[float, float, float]  # second colour the pattern mixes in
    pattern: int = PLAIN
    scale: float = 0.05  # pattern period or band half-width, metres


@dataclass
class Mesh:
    """Vertices (N, 3) float64, triangles (M, 3) int32, and a material index per triangle."""

    vertices: np.ndarray
    triangles: np.ndarray
    tri_material: np.ndarray

    @staticmethod
    def empty() -> "Mesh":
        return Mesh(np.zeros((0, 3)), np.zeros((0, 3), np.int32), np.zeros(0, np.int32))

    def add(self, other: "Mesh") -> "Mesh":
        off = len(self.vertices)
        return Mesh(
            np.vstack([self.vertices, other.vertices]),
            np.vstack([self.triangles, other.triangles + off]).astype(np.int32),
            np.concatenate([self.tri_material, other.tri_material]).astype(np.int32),
        )

    def transformed(self, rot: np.ndarray, trans) -> "Mesh":
        return Mesh(self.vertices @ np.asarray(rot).T + np.asarray(trans), self.triangles, self.tri_material)


def _mesh(v: np.ndarray, f: np.ndarray, mat: int) -> Mesh:
    return Mesh(np.asarray(v, float), np.asarray(f, np.int32), np.full(len(f), mat, np.int32))


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


_BOX_F = np.array(
    [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
     [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]]
)


def box(center, size, mat: int) -> Mesh:
    sx, sy, sz = (float(s) / 2 for s in size)
    v = np.array([[-sx, -sy, -sz], [sx, -sy, -sz], [sx, sy, -sz], [-sx, sy, -sz],
                  [-sx, -sy, sz], [sx, -sy, sz], [sx, sy, sz], [-sx, sy, sz]]) + np.asarray(center, float)
    return _mesh(v, _BOX_F, mat)


def cylinder(center, radius: float, height: float, mat: int, *, rx: float | None = None, ry: float | None = None,
             top: bool = True, bottom: bool = True, n: int = 20) -> Mesh:
    """A z-axis cylinder (elliptic when rx/ry are given), optionally without its top or bottom cap."""
    rx = radius if rx is None else rx
    ry = radius if ry is None else ry
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    ring = np.stack([rx * np.cos(a), ry * np.sin(a)], 1)
    h = height / 2
    v = np.vstack([np.c_[ring, np.full(n, -h)], np.c_[ring, np.full(n, h)], [[0, 0, -h], [0, 0, h]]])
    f = []
    for i in range(n):
        j = (i + 1) % n
        f += [[i, j, n + j], [i, n + j, n + i]]
        if bottom:
            f.append([2 * n, j, i])
        if top:
            f.append([2 * n + 1, n + i, n + j])
    return _mesh(v + np.asarray(center, float), np.array(f), mat)


def frustum(center, r_bottom: float, r_top: float, height: float, mat: int, n: int = 20) -> Mesh:
    """A z-axis truncated cone (r_top may be ~0 for a cone)."""
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    h = height / 2
    v = np.vstack([np.c_[r_bottom * np.cos(a), r_bottom * np.sin(a), np.full(n, -h)],
                   np.c_[r_top * np.cos(a), r_top * np.sin(a), np.full(n, h)], [[0, 0, -h], [0, 0, h]]])
    f = []
    for i in range(n):
        j = (i + 1) % n
        f += [[i, j, n + j], [i, n + j, n + i], [2 * n, j, i], [2 * n + 1, n + i, n + j]]
    return _mesh(v + np.asarray(center, float), np.array(f), mat)


def ellipsoid(center, radii, mat: int, *, n_lat: int = 10, n_lon: int = 18, lower_only: bool = False) -> Mesh:
    """A UV ellipsoid; ``lower_only`` keeps the open lower half (a bowl's shell)."""
    lat_max = 0.0 if lower_only else math.pi / 2
    lats = np.linspace(-math.pi / 2, lat_max, n_lat + 1)
    lons = np.linspace(0, 2 * math.pi, n_lon, endpoint=False)
    la, lo = np.meshgrid(lats, lons, indexing="ij")
    v = np.stack([np.cos(la) * np.cos(lo) * radii[0], np.cos(la) * np.sin(lo) * radii[1], np.sin(la) * radii[2]], -1).reshape(-1, 3)
    f = []
    for i in range(n_lat):
        for j in range(n_lon):
            k = (j + 1) % n_lon
            a, b, c, d = i * n_lon + j, i * n_lon + k, (i + 1) * n_lon + k, (i + 1) * n_lon + j
            f += [[a, b, c], [a, c, d]]
    return _mesh(v + np.asarray(center, float), np.array(f), mat)


def torus_arc(center, major: float, minor: float, a0: float, a1: float, mat: int, n_major: int = 14, n_minor: int = 8) -> Mesh:
    """Part of a torus in the x-y plane between angles a0 and a1 (a banana, a mug handle)."""
    u = np.linspace(a0, a1, n_major + 1)
    w = np.linspace(0, 2 * math.pi, n_minor, endpoint=False)
    uu, ww = np.meshgrid(u, w, indexing="ij")
    taper = 0.45 + 0.55 * np.sin(np.pi * (uu - a0) / max(a1 - a0, 1e-9)) if a1 - a0 < 2 * math.pi else 1.0
    r = major + minor * taper * np.cos(ww)
    v = np.stack([r * np.cos(uu), r * np.sin(uu), minor * taper * np.sin(ww)], -1).reshape(-1, 3)
    f = []
    for i in range(n_major):
        for j in range(n_minor):
            k = (j + 1) % n_minor
            a, b, c, d = i * n_minor + j, i * n_minor + k, (i + 1) * n_minor + k, (i + 1) * n_minor + j
            f += [[a, b, c], [a, c, d]]
    return _mesh(v + np.asarray(center, float), np.array(f), mat)


def open_box(size, wall: float, mat_out: int, mat_in: int) -> Mesh:
    """An open-top container as five thin boxes (floor and four walls), centred on its bounding box."""
    sx, sy, sz = size
    m = box((0, 0, -sz / 2 + wall / 2), (sx, sy, wall), mat_in)
    m = m.add(box((sx / 2 - wall / 2, 0, 0), (wall, sy, sz), mat_out))
    m = m.add(box((-sx / 2 + wall / 2, 0, 0), (wall, sy, sz), mat_out))
    m = m.add(box((0, sy / 2 - wall / 2, 0), (sx - 2 * wall, wall, sz), mat_out))
    return m.add(box((0, -sy / 2 + wall / 2, 0), (sx - 2 * wall, wall, sz), mat_out))


# --- materials -----------------------------------------------------------------------------------

def _c(hexstr: str) -> tuple[float, float, float]:
    return tuple(int(hexstr[i : i + 2], 16) / 255.0 for i in (0, 2, 4))  # type: ignore[return-value]


# Per class: a list of parts' materials per variant. Variant k picks palette k of each part.
# Each entry: (pattern, scale, [(a, b) for 4 variants]).

PALETTES: dict[str, dict[str, tuple[int, float, list[tuple[str, str]]]]] = {
    "ball": {"skin": (BAND, 0.014, [("e8202a", "f4f4f0"), ("1f5fd6", "f4f4f0"), ("f2c21b", "e8202a"), ("22a845", "f4f4f0")])},
    "box": {
        "out": (GRAIN, 0.025, [("b98a55", "a57a48"), ("c39a66", "ad8352"), ("a9794a", "946a40"), ("bf9a6e", "aa875e")]),
        "in": (PLAIN, 0.05, [("9c7446", "9c7446"), ("a6804f", "a6804f"), ("8d653b", "8d653b"), ("a38257", "a38257")]),
    },
    "crackers_box": {"skin": (BAND, 0.035, [("cf1b1b", "f7d117"), ("d42a1c", "f5c40e"), ("b81414", "f9dc3a"), ("e03a22", "f2cb1d")])},
    "drill": {
        "body": (PLAIN, 0.05, [("f2b705", "f2b705"), ("2a8c3c", "2a8c3c"), ("1c4fb0", "1c4fb0"), ("cc2a1d", "cc2a1d")]),
        "grip": (DOTS, 0.012, [("1a1a1a", "3a3a3a"), ("202020", "404040"), ("181818", "383838"), ("222222", "444444")]),
        "chuck": (RIBS, 0.01, [("8a8a8a", "4a4a4a"), ("909090", "505050"), ("858585", "454545"), ("959595", "555555")]),
    },
    "mug": {
        "skin": (DOTS, 0.02, [("f0eee8", "2a5db0"), ("2a5db0", "f0eee8"), ("2f8f5b", "f0eee8"), ("e0dccd", "c0392b")]),
    },
    "bottle": {
        "glass": (BAND, 0.035, [("2e8b57", "f2f2f2"), ("3b6fb6", "f2f2f2"), ("8a5a2b", "f2e6c8"), ("9fb8c4", "e8412c")]),
        "cap": (PLAIN, 0.05, [("d0d0d0", "d0d0d0"), ("1f3f9f", "1f3f9f"), ("c01010", "c01010"), ("f0f0f0", "f0f0f0")]),
    },
    "bowl": {"skin": (RINGS, 0.02, [("f5f2ea", "c9c2b0"), ("c8382c", "e8a090"), ("2f6fc0", "90b8e8"), ("e6d2a8", "b89c6c")])},
    "can": {"skin": (HSTRIPE, 0.03, [("d01c1f", "c8c8c8"), ("c0c4c8", "4a6fd0"), ("2a5fc8", "c8c8c8"), ("2c9c45", "e8e8e8")])},
    "chair": {
        "wood": (GRAIN, 0.02, [("7b4a25", "5e361a"), ("202020", "303030"), ("6b6b70", "55555a"), ("23407a", "1a3060")]),
        "legs": (PLAIN, 0.05, [("3a3a3a", "3a3a3a"), ("9a9a9a", "9a9a9a"), ("2a2a2a", "2a2a2a"), ("b0b0b0", "b0b0b0")]),
    },
    "table": {
        "top": (GRAIN, 0.03, [("a87442", "8c5e33"), ("d8c29a", "c4ab80"), ("5a3a22", "46301a"), ("e8e8e4", "d8d8d4")]),
        "legs": (PLAIN, 0.05, [("4a3020", "4a3020"), ("8a8a8a", "8a8a8a"), ("2a2a2a", "2a2a2a"), ("c0c0c0", "c0c0c0")]),
    },
    "cone": {
        "skin": (HSTRIPE, 0.075, [("ff6a10", "f6f6f6"), ("ff5a00", "f0f0f0"), ("f47b20", "ffffff"), ("ff4d1a", "eaeaea")]),
        "base": (PLAIN, 0.05, [("202020", "202020"), ("2a2a2a", "2a2a2a"), ("1a1a1a", "1a1a1a"), ("303030", "303030")]),
    },
    "barrel": {"skin": (RIBS, 0.2, [("1f4fa8", "0f2f68"), ("b52a1a", "701a10"), ("2e7d32", "1b4d1e"), ("8c9096", "50545a")])},
    "bucket": {
        "out": (RIBS, 0.07, [("f57c00", "b85c00"), ("2196f3", "1565c0"), ("eeeeee", "b0b0b0"), ("fdd835", "c0a000")]),
        "in": (PLAIN, 0.05, [("d06800", "d06800"), ("1a7ad0", "1a7ad0"), ("d0d0d0", "d0d0d0"), ("e0c020", "e0c020")]),
    },
    "backpack": {
        "fabric": (NOISE, 0.012, [("23305c", "2c3a6c"), ("1c1c1c", "2a2a2a"), ("9c1c26", "b02530"), ("3c5a2a", "4a6a34")]),
        "pocket": (CHECK, 0.02, [("3a4a80", "2a3a70"), ("3a3a3a", "2a2a2a"), ("c03038", "a02028"), ("5a7a3a", "4a6a2a")]),
    },
    "book": {
        "cover": (VSTRIPE, 0.04, [("7a1f3d", "d4af37"), ("1d3d7a", "e8e8e8"), ("2a6a3a", "e8d8a0"), ("e0a020", "202020")]),
        "pages": (HSTRIPE, 0.003, [("f4f0e4", "dcd6c6"), ("f4f0e4", "dcd6c6"), ("f4f0e4", "dcd6c6"), ("f4f0e4", "dcd6c6")]),
    },
    "hammer": {
        "handle": (GRAIN, 0.012, [("c89050", "a87438"), ("d04020", "a03018"), ("1a1a1a", "f0c000"), ("c89050", "a87438")]),
        "head": (PLAIN, 0.05, [("5a5e64", "5a5e64"), ("70747a", "70747a"), ("3a3e44", "3a3e44"), ("84888e", "84888e")]),
    },
    "banana": {"skin": (NOISE, 0.01, [("f2d43a", "c8a81e"), ("e8d040", "a8b428"), ("f6dc50", "b08a20"), ("eacb2c", "d0b020")])},
    "apple": {
        "skin": (NOISE, 0.015, [("c2121c", "e05030"), ("7cc242", "a0d060"), ("b0101a", "e8c040"), ("d8302a", "f08a40")]),
        "stem": (PLAIN, 0.05, [("4a2e14", "4a2e14")] * 4),
    },
    "plant": {
        "leaves": (NOISE, 0.035, [("2e7d32", "0f4a14"), ("388e3c", "1b5e20"), ("4c8c2a", "24561a"), ("2a6a40", "0c3a20")]),
        "pot": (RIBS, 0.06, [("b5562c", "8a3c1c"), ("e8e4dc", "b8b4ac"), ("3a3a3a", "202020"), ("7a4a2a", "5a3418")]),
    },
    "laptop": {
        "shell": (PLAIN, 0.05, [("b8bcc2", "b8bcc2"), ("2a2a2e", "2a2a2e"), ("d8d8dc", "d8d8dc"), ("6a6e76", "6a6e76")]),
        "screen": (CHECK, 0.03, [("10243c", "1a3a5c"), ("0c1c30", "183050"), ("14283e", "20406a"), ("102040", "1c3460")]),
    },
}

STATIC_MATERIALS: dict[str, Material] = {
    "floor_indoor": Material(_c("9a968e"), _c("8a867e"), CHECK, 0.5),
    "floor_outdoor": Material(_c("5c7a3a"), _c("4a6630"), NOISE, 0.25),
    "wall": Material(_c("dcd8cc"), _c("cfcabd"), NOISE, 0.3),
    "obstacle_indoor": Material(_c("5a6472"), _c("4e5864"), VSTRIPE, 0.25),
    "obstacle_outdoor": Material(_c("8a8680"), _c("77736c"), NOISE, 0.12),
}


def class_material(cls: str, part: str, variant: int) -> Material:
    pattern, scale, pal = PALETTES[cls][part]
    a, b = pal[variant % len(pal)]
    return Material(_c(a), _c(b), pattern, scale)


class MaterialTable:
    """Interns materials so every triangle refers to a row of one table."""

    def __init__(self) -> None:
        self.rows: list[Material] = []
        self._index: dict[Material, int] = {}

    def id(self, m: Material) -> int:
        if m not in self._index:
            self._index[m] = len(self.rows)
            self.rows.append(m)
        return self._index[m]


def class_mesh(cls: str, size, variant: int, mats: MaterialTable, wall: float = 0.02) -> Mesh:
    """The mesh of one object of class ``cls`` with bounding box ``size``, local frame, centre origin."""
    sx, sy, sz = (float(s) for s in size)

    def m(part: str) -> int:
        return mats.id(class_material(cls, part, variant))

    if cls == "ball":
        r = min(sx, sy, sz) / 2
        return ellipsoid((0, 0, 0), (r, r, r), m("skin"))
    if cls == "box":
        return open_box((sx, sy, sz), wall, m("out"), m("in"))
    if cls == "crackers_box":
        return box((0, 0, 0), (sx, sy, sz), m("skin"))
    if cls == "drill":
        body_r = sz * 0.16
        mesh = cylinder((0, 0, 0), body_r, sx * 0.75, m("body"))
        mesh = mesh.transformed(_ry(math.pi / 2), (-sx * 0.1, 0, sz / 2 - body_r))
        mesh = mesh.add(box((-sx * 0.2, 0, -sz * 0.05), (sx * 0.22, sy * 0.8, sz * 0.55), m("grip")))
        mesh = mesh.add(box((-sx * 0.2, 0, -sz / 2 + sz * 0.1), (sx * 0.45, sy, sz * 0.2), m("body")))
        chuck = cylinder((0, 0, 0), body_r * 0.5, sx * 0.22, m("chuck")).transformed(_ry(math.pi / 2), (sx * 0.38, 0, sz / 2 - body_r))
        return mesh.add(chuck)
    if cls == "mug":
        r = min(sx, sy) * 0.38
        mesh = cylinder((-sx * 0.1, 0, 0), r, sz, m("skin"), top=False)
        mesh = mesh.add(cylinder((-sx * 0.1, 0, 0), r * 0.9, sz * 0.98, m("skin"), top=False, bottom=False))
        handle = torus_arc((0, 0, 0), sz * 0.28, 0.008, -math.pi / 2, math.pi / 2, m("skin"), n_major=8, n_minor=6)
        return mesh.add(handle.transformed(_rx(math.pi / 2), (sx * 0.1 + r * 0.6, 0, 0)))
    if cls == "bottle":
        r = min(sx, sy) / 2
        mesh = cylinder((0, 0, -sz * 0.15), r, sz * 0.7, m("glass"))
        mesh = mesh.add(frustum((0, 0, sz * 0.27), r, r * 0.4, sz * 0.14, m("glass")))
        mesh = mesh.add(cylinder((0, 0, sz * 0.39), r * 0.4, sz * 0.1, m("glass")))
        return mesh.add(cylinder((0, 0, sz * 0.47), r * 0.45, sz * 0.06, m("cap")))
    if cls == "bowl":
        return ellipsoid((0, 0, sz / 2), (sx / 2, sy / 2, sz), m("skin"), lower_only=True)
    if cls == "can":
        return cylinder((0, 0, 0), min(sx, sy) / 2, sz, m("skin"))
    if cls in ("chair", "table"):
        top_part, leg_part = ("wood", "legs") if cls == "chair" else ("top", "legs")
        seat_h = sz * 0.53 if cls == "chair" else sz
        th = 0.04
        mesh = box((0, 0, -sz / 2 + seat_h - th / 2), (sx, sy, th), m(top_part))
        leg = 0.04
        for ix in (-1, 1):
            for iy in (-1, 1):
                mesh = mesh.add(box((ix * (sx / 2 - leg), iy * (sy / 2 - leg), -sz / 2 + (seat_h - th) / 2), (leg, leg, seat_h - th), m(leg_part)))
        if cls == "chair":
            back_h = sz - seat_h
            mesh = mesh.add(box((-sx / 2 + 0.02, 0, sz / 2 - back_h / 2), (0.04, sy, back_h), m(top_part)))
        return mesh
    if cls == "cone":
        mesh = box((0, 0, -sz / 2 + 0.015), (sx, sy, 0.03), m("base"))
        return mesh.add(frustum((0, 0, 0.015), min(sx, sy) * 0.38, 0.02, sz - 0.03, m("skin")))
    if cls == "barrel":
        return cylinder((0, 0, 0), min(sx, sy) / 2, sz, m("skin"), n=24)
    if cls == "bucket":
        r = min(sx, sy) / 2
        mesh = frustum((0, 0, 0), r * 0.85, r, sz, m("out"))
        # open top: drop the top cap's triangles, keep walls and bottom; the inside is its own shell
        n = 20
        keep = np.ones(len(mesh.triangles), bool)
        keep[3::4] = False
        mesh = Mesh(mesh.vertices, mesh.triangles[keep], mesh.tri_material[keep])
        inner = frustum((0, 0, 0.01), r * 0.85 - 0.01, r - 0.01, sz - 0.02, m("in"), n=n)
        keep = np.ones(len(inner.triangles), bool)
        keep[3::4] = False
        return mesh.add(Mesh(inner.vertices, inner.triangles[keep], inner.tri_material[keep]))
    if cls == "backpack":
        mesh = box((-sx * 0.05, -sy * 0.1, -sz * 0.05), (sx * 0.9, sy * 0.7, sz * 0.9), m("fabric"))
        mesh = mesh.add(ellipsoid((-sx * 0.05, -sy * 0.1, sz * 0.38), (sx * 0.45, sy * 0.35, sz * 0.1), m("fabric")))
        return mesh.add(box((0, sy * 0.3, -sz * 0.15), (sx * 0.7, sy * 0.3, sz * 0.45), m("pocket")))
    if cls == "book":
        c = sz * 0.15
        mesh = box((0, 0, -sz / 2 + c / 2), (sx, sy, c), m("cover"))
        mesh = mesh.add(box((0.003, 0, 0), (sx - 0.006, sy - 0.006, sz - 2 * c), m("pages")))
        mesh = mesh.add(box((-sx / 2 + 0.003, 0, 0), (0.006, sy, sz - 2 * c), m("cover")))
        return mesh.add(box((0, 0, sz / 2 - c / 2), (sx, sy, c), m("cover")))
    if cls == "hammer":
        mesh = box((-sx * 0.08, 0, -sz * 0.2), (sx * 0.84, sy * 0.28, sz * 0.6), m("handle"))
        return mesh.add(box((sx * 0.42, 0, 0), (sx * 0.16, sy, sz), m("head")))
    if cls == "banana":
        a0, a1 = math.radians(55), math.radians(125)
        major = sx * 0.45 / math.cos(a0)
        arc = torus_arc((0, 0, 0), major, min(sy, sz) / 2, a0, a1, m("skin"))
        return arc.transformed(np.eye(3), (0, -major * (1 + math.sin(a0)) / 2, 0))
    if cls == "apple":
        r = min(sx, sy) / 2
        mesh = ellipsoid((0, 0, -sz * 0.05), (r, r, sz * 0.45), m("skin"))
        return mesh.add(cylinder((0, 0, sz * 0.42), 0.005, sz * 0.16, m("stem"), n=6))
    if cls == "plant":
        pot_h = sz * 0.35
        mesh = frustum((0, 0, -sz / 2 + pot_h / 2), min(sx, sy) * 0.25, min(sx, sy) * 0.32, pot_h, m("pot"))
        return mesh.add(ellipsoid((0, 0, -sz / 2 + pot_h + (sz - pot_h) / 2), (sx / 2, sy / 2, (sz - pot_h) / 2), m("leaves"), n_lat=8, n_lon=14))
    if cls == "laptop":
        base_h = 0.02
        mesh = box((0, 0, -sz / 2 + base_h / 2), (sx, sy, base_h), m("shell"))
        tilt = math.radians(12)
        screen_h = (sz - base_h) / math.cos(tilt)
        # lid at the rear (+y) edge, leaning back; the screen faces the keyboard (-y)
        lid = box((0, -0.002, screen_h / 2), (sx * 0.96, 0.004, screen_h * 0.96), m("screen"))
        lid = lid.add(box((0, 0.003, screen_h / 2), (sx, 0.006, screen_h), m("shell")))
        return mesh.add(lid.transformed(_rx(-tilt), (0, sy / 2 - 0.01, -sz / 2 + base_h)))
    raise KeyError(f"no mesh for class {cls!r}")
