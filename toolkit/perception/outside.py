"""The out-of-generator held-out set: renders of hand-written worlds, never trained or calibrated on.

The generated held-out set (``data.EVAL``) comes from the same scene generator as the training data,
so it cannot show what a detector does on rooms it has never seen. This set is built from the worlds
in ``heldout_worlds/`` (written by hand in the ``aptk-world/1`` format: other room shapes, obstacle
sizes, clutter) and the looks ``heldout_worlds/manifest.yaml`` gives each (floor, wall and obstacle
materials, background, lighting). Every object is viewed from ``views.distance`` (1.2-3.5 m) with the
arm camera, small objects also from close range; views whose target is hidden are drawn again. The
result is a ``data.RenderedSet`` (with depth and poses) cached like the generated sets; its version
hashes the manifest and the world files, so editing a world re-renders it.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from ..atomic import atomic_path, write_json_atomic
from ..errors import PerceptionError
from ..progress import progress_bar
from ..sim.shapes import BAND, CHECK, DOTS, GRAIN, HSTRIPE, NOISE, PLAIN, RIBS, RINGS, VSTRIPE, Material
from ..transforms import Transform, quat_from_rpy

WORLDS_DIR = Path(__file__).resolve().parent / "heldout_worlds"
FORMAT = "aptk-perception-heldout/1"
PATTERNS = {"plain": PLAIN, "hstripe": HSTRIPE, "check": CHECK, "vstripe": VSTRIPE, "dots": DOTS, "noise": NOISE,
            "band": BAND, "grain": GRAIN, "rings": RINGS, "ribs": RIBS}
MIN_TARGET_PIXELS = 100  # a view whose target shows fewer pixels is drawn again
TRIES = 25


def _hex(s, where: str) -> tuple[float, float, float]:
    s = str(s)
    if len(s) != 6 or any(ch not in "0123456789abcdefABCDEF" for ch in s):
        raise PerceptionError(f"{where}: expected a colour as 6 hex digits, got {s!r}")
    return tuple(int(s[i : i + 2], 16) / 255.0 for i in (0, 2, 4))  # type: ignore[return-value]


def material(d, where: str) -> Material:
    if not isinstance(d, dict) or not {"a", "b", "pattern"} <= set(d):
        raise PerceptionError(f"{where}: a look needs a, b (hex colours) and pattern, got {d!r}")
    if d["pattern"] not in PATTERNS:
        raise PerceptionError(f"{where}: unknown pattern {d['pattern']!r}; patterns are {', '.join(PATTERNS)}")
    scale = float(d.get("scale", 0.1))
    if not scale > 0:
        raise PerceptionError(f"{where}: scale must be positive, got {scale}")
    return Material(_hex(d["a"], f"{where}.a"), _hex(d["b"], f"{where}.b"), PATTERNS[d["pattern"]], scale)


@dataclass(frozen=True)
class HeldoutWorld:
    path: Path
    lighting: tuple[float, float]
    background: tuple[float, float, float] | None
    looks: dict[str, Material]


@dataclass(frozen=True)
class Manifest:
    worlds: tuple[HeldoutWorld, ...]
    per_object: int
    distance: tuple[float, float]
    close_per_object: int
    close_distance: tuple[float, float]
    seed: int
    version: str


def load_manifest(folder: Path | None = None) -> Manifest:
    folder = Path(folder) if folder is not None else WORLDS_DIR
    mpath = folder / "manifest.yaml"
    if not mpath.is_file():
        raise PerceptionError(f"no out-of-generator manifest at {mpath}")
    text = mpath.read_text()
    d = yaml.safe_load(text) or {}
    if d.get("format") != FORMAT:
        raise PerceptionError(f"{mpath}: format must be {FORMAT}, got {d.get('format')!r}")
    v = d.get("views") or {}
    h = hashlib.sha1(text.encode())
    worlds = []
    for i, w in enumerate(d.get("worlds") or []):
        where = f"{mpath}: worlds[{i}]"
        p = folder / str(w.get("file", ""))
        if not p.is_file():
            raise PerceptionError(f"{where}: world file {p} not found")
        h.update(p.read_bytes())
        looks = {k: material(m, f"{where}.looks.{k}") for k, m in (w.get("looks") or {}).items()}
        light = tuple(float(x) for x in w.get("lighting", (1.0, 1.0)))
        bg = _hex(w["background"], f"{where}.background") if w.get("background") else None
        worlds.append(HeldoutWorld(p, light, bg, looks))
    if not worlds:
        raise PerceptionError(f"{mpath}: lists no worlds")
    return Manifest(tuple(worlds), int(v.get("per_object", 2)), tuple(v.get("distance", (1.2, 3.5))),
                    int(v.get("close_per_object", 1)), tuple(v.get("close_distance", (0.7, 1.3))),
                    int(v.get("seed", 0)), h.hexdigest()[:12])


def _pose_clear(world, x: float, y: float) -> bool:
    from ..sim.world import _rect_corners, rects_overlap

    xmin, ymin, xmax, ymax = world.bounds
    if not (xmin + 0.35 < x < xmax - 0.35 and ymin + 0.35 < y < ymax - 0.35):
        return False
    fp = _rect_corners(x, y, 0.0, 0.8, 0.8)
    return not (any(rects_overlap(fp, o.footprint()) for o in world.objects if o.parent is None)
                or any(rects_overlap(fp, ob.footprint()) for ob in world.obstacles))


def _view(world, rng: np.random.Generator, target, distance) -> tuple[Transform, Transform] | None:
    from ..sim.camera import camera_in_base

    for _ in range(40):
        d = float(rng.uniform(*distance))
        a = float(rng.uniform(-math.pi, math.pi))
        x, y = target.position[0] + d * math.cos(a), target.position[1] + d * math.sin(a)
        if not _pose_clear(world, x, y):
            continue
        yaw = math.atan2(target.position[1] - y, target.position[0] - x) + float(rng.normal(0.0, 0.15))
        base = Transform.from_xy_yaw(x, y, yaw)
        cam = base @ camera_in_base()
        dz = float(rng.uniform(-0.05, 0.05))
        tilt = Transform((0.0, 0.0, 0.0), quat_from_rpy(float(rng.normal(0, 0.02)), float(rng.normal(0, 0.04)), 0.0))
        cam = Transform((cam.translation[0], cam.translation[1], cam.translation[2] + dz), cam.rotation) @ tilt
        return base, cam
    return None


def build_outside(root: Path | None = None, folder: Path | None = None, *, quiet: bool = False, force: bool = False):
    """Render the out-of-generator set into the cache (or reuse it); returns a ``data.RenderedSet``."""
    from ..classes import CLASS_NAMES, class_index
    from ..sim.camera import default_intrinsics
    from ..sim.render import Renderer, SceneModel
    from ..sim.world import load_world
    from . import data as D
    from .scenes import SMALL

    man = load_manifest(folder)
    root = Path(root) if root is not None else D.CACHE
    out = root / f"outside-{man.version}"
    if (out / "meta.json").is_file() and not force:
        return D.RenderedSet(out)
    worlds = [load_world(w.path) for w in man.worlds]
    k = default_intrinsics(320, 240)
    plans = []  # (world index, object index, distance range)
    for wi, world in enumerate(worlds):
        for oi, o in enumerate(world.objects):
            plans += [(wi, oi, man.distance)] * man.per_object
            if o.class_name in SMALL:
                plans += [(wi, oi, man.close_distance)] * man.close_per_object
    rng = np.random.default_rng(man.seed)
    images, depths, poses, rows, names = [], [], [], [], []
    with progress_bar("render outside", len(plans), quiet=quiet, unit="img") as advance:
        rens = {}
        for wi, oi, dist in plans:
            world, hw = worlds[wi], man.worlds[wi]
            if wi not in rens:
                rens[wi] = Renderer(world, k, seed=man.seed + wi, max_range=8.0, model=SceneModel(world, hw.looks))
                if hw.background is not None:
                    rens[wi].background = np.array(hw.background, np.float32)
            ren = rens[wi]
            target = world.objects[oi]
            best = None
            for _ in range(TRIES):
                v = _view(world, rng, target, dist)
                if v is None:
                    break
                res = ren.render(v[1], lighting=float(rng.uniform(*hw.lighting)))
                if best is None or res.visible_pixels.get(target.id, 0) > best[1].visible_pixels.get(target.id, 0):
                    best = (v, res)
                if res.visible_pixels.get(target.id, 0) >= MIN_TARGET_PIXELS:
                    break
            advance(1)
            if best is None:
                continue
            (base, cam), res = best
            i = len(images)
            images.append(res.rgb)
            depths.append(res.depth)
            poses.append((cam.as_pose7(), base.as_pose7()))
            names.append(f"{world.name}:{target.id}")
            c = np.asarray(cam.translation)
            for oid, box in res.boxes.items():
                o = world.by_id[oid]
                rows.append((i, class_index(o.class_name), *box, res.visible_pixels[oid],
                             float(np.linalg.norm(np.asarray(o.position) - c)), *o.position,
                             1 if o.parent_relation == "inside" else 0))
    if not images:
        raise PerceptionError(f"no views could be placed in the worlds of {WORLDS_DIR}")
    with atomic_path(out, is_dir=True) as tmp:
        np.save(tmp / "images.npy", np.stack(images))
        np.save(tmp / "depth.npy", np.stack(depths).astype(np.float32))
        np.save(tmp / "poses.npy", np.array(poses, dtype=np.float64))
        D.save_labels(tmp, rows)
        write_json_atomic(tmp / "meta.json", {
            "format": "aptk-detector-data/1", "name": "outside", "version": man.version,
            "worlds": [w.path.name for w in man.worlds], "views": names, "images": len(images), "objects": len(rows),
            "classes": list(CLASS_NAMES)})
    return D.RenderedSet(out)
