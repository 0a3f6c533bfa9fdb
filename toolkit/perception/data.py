"""Rendered detector data sets, made once from seeds and cached under ``.aptk-cache/perception/``.

A set is ``images.npy`` (N, H, W, 3) uint8, ``labels.npz`` (one row per visible object: image index,
class index, box x0 y0 x1 y1, visible pixel count, range from the camera, object centre in the map
frame) and ``meta.json`` (seeds, counts, the data version). Evaluation sets also keep ``depth.npy``
and the camera poses, for the 3D checks. The data version hashes the generator's parameters, so a
model records exactly which data it was trained on.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..atomic import atomic_path, write_json_atomic
from ..classes import CLASS_NAMES, class_index
from ..errors import PerceptionError
from ..progress import progress_bar
from ..resources import cache_dir

CACHE = cache_dir("perception")
GENERATOR_VERSION = 2  # bump when scenes.py or the label rules change


@dataclass(frozen=True)
class DataSpec:
    name: str
    scene_seed0: int  # scenes use seeds scene_seed0 .. scene_seed0 + scenes - 1
    scenes: int
    views_per_scene: int
    view_seed: int
    depth: bool = False
    width: int = 320
    height: int = 240
    # Share of views aimed at a small object (scenes.SMALL) from close range (``close_range`` m):
    # from 1-5.5 m an apple or a banana almost never covers 16 x 16 pixels, so without these views
    # the small classes have hardly any evaluable (or learnable) instances.
    close_views: float = 0.0
    close_range: tuple[float, float] = (0.9, 2.0)
    # Classes the close views aim at (default: all of scenes.SMALL present in the scene).
    close_classes: tuple[str, ...] = ()
    # Domain randomization: rooms of random shape with cabinets, crates and pillars of random size,
    # random floor / wall / obstacle looks and background, wider camera height, tilt and lighting,
    # and camera effects on the image (colour cast, gamma, blur, noise): see scenes.random_scene.
    randomize: bool = False

    def version(self) -> str:
        d = asdict(self) | {"generator": GENERATOR_VERSION}
        d.pop("name")
        if not self.close_views:  # sets made before close views existed keep their version
            d.pop("close_views")
            d.pop("close_range")
        else:
            d["close_range"] = list(self.close_range)
        if not self.close_classes:  # nor do sets whose close views aim at every small class
            d.pop("close_classes")
        else:
            d["close_classes"] = list(self.close_classes)
        if not self.randomize:
            d.pop("randomize")
        return hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()[:12]


# Training scenes and held-out scenes never share a seed (evaluation seeds start at 1,000,000).
TRAIN = DataSpec("train", scene_seed0=1, scenes=160, views_per_scene=20, view_seed=11)
# Extra training views of the small classes from close range (scene seeds 10,000-10,159), used by the
# detectors whose recipe asks for them (TrainConfig.overrides).
TRAIN_CLOSE = DataSpec("train-close", scene_seed0=10_000, scenes=160, views_per_scene=10, view_seed=10_011,
                       close_views=0.7)
# Close views (0.6-1.4 m) of the four smallest classes: from 0.9-2 m an apple, a banana, a mug or a
# hammer rarely covers 16 x 16 pixels, so the two sets above hold only 20-150 learnable instances
# of each (scene seeds 20,000-20,299).
TRAIN_SMALL = DataSpec("train-small", scene_seed0=20_000, scenes=300, views_per_scene=8, view_seed=20_011,
                       close_views=0.9, close_range=(0.6, 1.4), close_classes=("apple", "banana", "mug", "hammer"))
# The held-out set: 200 scenes (seeds from 1,000,000), 12 views each, half of them close views of
# small objects, so every class has enough evaluable instances (the first 60-scene, 1-5.5 m set had
# 2 bananas and 5 apples of 16 x 16 pixels).
EVAL = DataSpec("eval", scene_seed0=1_000_000, scenes=200, views_per_scene=12, view_seed=1_000_011, depth=True,
                close_views=0.5)
# Domain-randomized training views (scene seeds 30,000-30,239), used by the recipes that say ``dr``.
TRAIN_DR = DataSpec("train-dr", scene_seed0=30_000, scenes=240, views_per_scene=10, view_seed=30_011,
                    close_views=0.4, randomize=True)
# The threshold set: the detectors' operating thresholds are picked here, on scenes no detector was
# trained or selected on (seeds from 3,000,000), domain-randomized: rooms unlike the generator's.
CALIB = DataSpec("calib", scene_seed0=3_000_000, scenes=80, views_per_scene=10, view_seed=3_000_011, depth=True,
                 close_views=0.5, randomize=True)
# The default-look calibration set (seeds from 4,000,000): scenes drawn like the worlds the robot is run in
# (the generator's default looks, as in ``EVAL``), which no detector is trained or selected on. The score
# calibrations (P(real | score), size) are fitted here, so their base rates are those of those worlds; the
# operating thresholds are picked on ``CALIB``, where the detectors fire falsely.
CALIB_DEFAULT = DataSpec("calib-default", scene_seed0=4_000_000, scenes=80, views_per_scene=10, view_seed=4_000_011,
                         depth=True, close_views=0.5)
EVAL_V1 = DataSpec("eval", scene_seed0=1_000_000, scenes=60, views_per_scene=12, view_seed=1_000_011, depth=True)
SMOKE = DataSpec("smoke", scene_seed0=500_000, scenes=3, views_per_scene=6, view_seed=500_011)
SMOKE_CALIB = DataSpec("smoke-calib", scene_seed0=2_500_000, scenes=2, views_per_scene=4, view_seed=2_500_011,
                       depth=True, randomize=True)
SMOKE_CALIB_DEFAULT = DataSpec("smoke-calib-default", scene_seed0=2_600_000, scenes=2, views_per_scene=4,
                               view_seed=2_600_011, depth=True)
SMOKE_EVAL = DataSpec("smoke-eval", scene_seed0=2_000_000, scenes=2, views_per_scene=4, view_seed=2_000_011, depth=True)


class RenderedSet:
    """A cached set: ``images`` (memory-mapped), ``labels`` columns, ``depth`` and poses when kept."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        meta = self.path / "meta.json"
        if not meta.is_file():
            raise PerceptionError(f"{self.path} is not a rendered detector set (no meta.json)")
        self.meta = json.loads(meta.read_text())
        self.images = np.load(self.path / "images.npy", mmap_mode="r")
        lab = np.load(self.path / "labels.npz")
        self.labels = {k: lab[k] for k in lab.files}
        dp = self.path / "depth.npy"
        self.depth = np.load(dp, mmap_mode="r") if dp.is_file() else None
        pp = self.path / "poses.npy"
        self.poses = np.load(pp) if pp.is_file() else None  # (N, 2, 7): camera, base
        img = self.labels["image"]
        order = np.argsort(img, kind="stable")
        starts = np.searchsorted(img[order], np.arange(len(self.images) + 1))
        self._rows = [order[starts[i] : starts[i + 1]] for i in range(len(self.images))]

    def __len__(self) -> int:
        return len(self.images)

    @property
    def version(self) -> str:
        return self.meta["version"]

    def rows(self, i: int) -> np.ndarray:
        """Label rows of image ``i``."""
        return self._rows[i]


class _ConcatImages:
    def __init__(self, parts) -> None:
        self.parts = parts
        self.offsets = np.cumsum([0] + [len(p) for p in parts])
        self.shape = (int(self.offsets[-1]), *parts[0].shape[1:])

    def __len__(self) -> int:
        return int(self.offsets[-1])

    def __getitem__(self, i: int):
        k = int(np.searchsorted(self.offsets, i, side="right") - 1)
        return self.parts[k][i - self.offsets[k]]


class ConcatSet:
    """Several rendered sets seen as one (images indexed in order), for training on extra views."""

    def __init__(self, sets) -> None:
        self.sets = list(sets)
        self.path = self.sets[0].path
        self.meta = self.sets[0].meta
        self.images = _ConcatImages([s.images for s in self.sets])
        self.depth = None  # training sets carry none
        offs = self.images.offsets
        self.labels = {k: np.concatenate([s.labels[k] + (offs[j] if k == "image" else 0)
                                          for j, s in enumerate(self.sets)]) for k in self.sets[0].labels}
        self._rows = [r + sum(len(s.labels["image"]) for s in self.sets[:j])
                      for j, s in enumerate(self.sets) for r in s._rows]

    def __len__(self) -> int:
        return len(self.images)

    @property
    def version(self) -> str:
        return "+".join(s.version for s in self.sets)

    def rows(self, i: int) -> np.ndarray:
        return self._rows[i]


def build(spec: DataSpec, root: Path | None = None, *, quiet: bool = False, force: bool = False) -> RenderedSet:
    """Render ``spec`` into the cache (or reuse it when present with the same version)."""
    from ..sim.render import Renderer, SceneModel
    from .scenes import SMALL, random_looks, random_scene, random_view

    root = Path(root) if root is not None else CACHE
    out = root / f"{spec.name}-{spec.version()}"
    if (out / "meta.json").is_file() and not force:
        return RenderedSet(out)
    n = spec.scenes * spec.views_per_scene
    rng = np.random.default_rng(spec.view_seed)
    fx_rng = np.random.default_rng([spec.view_seed, 5])  # camera effects of randomized sets
    rows: list[tuple] = []
    with atomic_path(out, is_dir=True) as tmp:
        images = np.lib.format.open_memmap(tmp / "images.npy", "w+", np.uint8, (n, spec.height, spec.width, 3))
        depth = (np.lib.format.open_memmap(tmp / "depth.npy", "w+", np.float32, (n, spec.height, spec.width))
                 if spec.depth else None)
        poses = np.zeros((n, 2, 7))
        i = 0
        from ..sim.camera import default_intrinsics

        k = default_intrinsics(spec.width, spec.height)
        with progress_bar(f"render {spec.name}", n, quiet=quiet, unit="img") as advance:
            for s in range(spec.scenes):
                world = random_scene(spec.scene_seed0 + s, randomize=spec.randomize)
                model = None
                if spec.randomize:
                    looks, background = random_looks(spec.scene_seed0 + s, world)
                    model = SceneModel(world, looks)
                ren = Renderer(world, k, seed=spec.view_seed + s, max_range=8.0, model=model)
                if spec.randomize:
                    ren.background = np.array(background, np.float32)
                classes = sorted({o.class_name for o in world.objects})
                present = {o.class_name for o in world.objects}
                small = sorted(present & set(spec.close_classes)) or sorted(present & set(SMALL))
                for _ in range(spec.views_per_scene):
                    # Class-balanced aim: a class present in the scene, then one of its objects.
                    close = bool(spec.close_views) and bool(small) and rng.random() < spec.close_views
                    pool = small if close else classes
                    cls = pool[int(rng.integers(len(pool)))]
                    cands = [j for j, o in enumerate(world.objects) if o.class_name == cls]
                    view = None
                    if close:
                        # Small objects on a table or chair come closest to the camera (it looks ahead
                        # and down from 1.3 m and sees the floor only from 1.5 m on): aim at those first.
                        up = [j for j in cands if world.objects[j].parent_relation == "on"]
                        cands = up or cands
                        view = random_view(world, rng, cands[int(rng.integers(len(cands)))],
                                           distance=tuple(spec.close_range), wide=spec.randomize)
                    while view is None:
                        view = random_view(world, rng, cands[int(rng.integers(len(cands)))], wide=spec.randomize)
                        if view is None:
                            cands2 = list(range(len(world.objects)))
                            view = random_view(world, rng, cands2[int(rng.integers(len(cands2)))], wide=spec.randomize)
                    res = ren.render(view.camera_pose, lighting=view.lighting)
                    images[i] = camera_effects(res.rgb, fx_rng) if spec.randomize else res.rgb
                    if depth is not None:
                        depth[i] = res.depth
                    poses[i, 0] = view.camera_pose.as_pose7()
                    poses[i, 1] = view.base_pose.as_pose7()
                    cam = np.asarray(view.camera_pose.translation)
                    for oid, box in res.boxes.items():
                        o = world.by_id[oid]
                        rng_m = float(np.linalg.norm(np.asarray(o.position) - cam))
                        rows.append((i, class_index(o.class_name), *box, res.visible_pixels[oid], rng_m, *o.position,
                                     1 if o.parent_relation == "inside" else 0))
                    i += 1
                    advance(1)
        images.flush()
        del images
        if depth is not None:
            depth.flush()
            del depth
        np.save(tmp / "poses.npy", poses)
        save_labels(tmp, rows)
        write_json_atomic(tmp / "meta.json", {
            "format": "aptk-detector-data/1", "name": spec.name, "version": spec.version(), "spec": asdict(spec),
            "generator": GENERATOR_VERSION, "images": n, "objects": len(rows), "classes": list(CLASS_NAMES),
        })
    return RenderedSet(out)


def camera_effects(rgb: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A different camera: per-channel gain (colour cast), gamma, sometimes a slight blur, extra noise."""
    import cv2

    x = rgb.astype(np.float32) / 255.0
    x = np.power(np.clip(x * rng.normal(1.0, 0.08, 3).astype(np.float32), 0.0, 1.0), float(rng.uniform(0.75, 1.35)))
    if rng.random() < 0.3:
        x = cv2.GaussianBlur(x, (0, 0), float(rng.uniform(0.5, 1.2)))
    x = x * 255.0 + rng.normal(0.0, float(rng.uniform(0.0, 6.0)), x.shape).astype(np.float32)
    return np.clip(x, 0, 255).astype(np.uint8)


def save_labels(folder: Path, rows: list[tuple]) -> None:
    """``labels.npz`` from rows (image, class, x0, y0, x1, y1, pixels, range, cx, cy, cz, inside)."""
    arr = np.array(rows, dtype=np.float64).reshape(-1, 12)
    np.savez(Path(folder) / "labels.npz", image=arr[:, 0].astype(np.int32), cls=arr[:, 1].astype(np.int32),
             box=arr[:, 2:6].astype(np.float32), pixels=arr[:, 6].astype(np.int32),
             range=arr[:, 7].astype(np.float32), center=arr[:, 8:11], inside=arr[:, 11].astype(np.int8))


def clear(root: Path | None = None) -> None:
    root = Path(root) if root is not None else CACHE
    if root.is_dir():
        shutil.rmtree(root)
