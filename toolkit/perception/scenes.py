"""Random cluttered scenes and camera views for training and evaluating the detectors.

Scenes are ordinary world specs (``aptk-world/1`` mappings parsed by ``toolkit.sim.world``) with more
clutter than a task world: 14-24 floor objects of random classes, variants and yaws, small objects
inside the open containers and on the tables and chairs, walls around. Views put the simulated
robot at 1-5.5 m from a chosen object, facing it with some yaw error, through the fixed arm pose
(with small height and pitch jitter), under random lighting. Everything follows from one seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..classes import BY_NAME, CLASS_NAMES
from ..transforms import Transform, quat_from_rpy
from ..sim.world import CONTAINER_WALL, WorldSpec, _rect_corners, parse_world, rects_overlap
from ..yamlpos import Located

SMALL = ("ball", "crackers_box", "drill", "mug", "bottle", "bowl", "can", "book", "hammer", "banana", "apple",
         "laptop", "backpack")
FLOOR = tuple(CLASS_NAMES)


def _size(cls: str, rng: np.random.Generator) -> tuple[float, float, float]:
    if cls == "box":
        return (float(rng.uniform(0.35, 0.7)), float(rng.uniform(0.3, 0.55)), float(rng.uniform(0.22, 0.45)))
    if cls == "table":
        return (float(rng.uniform(0.8, 1.4)), float(rng.uniform(0.5, 0.8)), float(rng.uniform(0.65, 0.78)))
    return BY_NAME[cls].size


def random_scene(seed: int, name: str | None = None) -> WorldSpec:
    """A cluttered world for detector training; the same seed gives the same world."""
    rng = np.random.default_rng(seed)
    env = "indoor" if rng.random() < 0.75 else "outdoor"
    half = float(rng.uniform(4.0, 6.0))
    bounds = (-half, -half, half, half)
    start = (0.0, 0.0)
    objects: list[dict] = []
    footprints: list[np.ndarray] = [_rect_corners(*start, 0.0, 1.2, 0.9)]
    n = int(rng.integers(14, 25))
    tries = 0
    classes = list(FLOOR)
    while len([o for o in objects if "pose" in o and "inside" not in o and "on" not in o]) < n and tries < 400:
        tries += 1
        cls = classes[int(rng.integers(len(classes)))]
        size = _size(cls, rng)
        margin = math.hypot(size[0], size[1]) / 2 + 0.15  # clear of the walls at any yaw
        x, y = rng.uniform(-half + margin, half - margin, 2)
        yaw = float(rng.uniform(-math.pi, math.pi))
        fp = _rect_corners(float(x), float(y), yaw, size[0] + 0.15, size[1] + 0.15)
        if any(rects_overlap(fp, f) for f in footprints):
            continue
        footprints.append(fp)
        oid = f"{cls}_{len(objects)}"
        o = {"id": oid, "class": cls, "pose": {"x": float(x), "y": float(y), "yaw": yaw}, "variant": int(rng.integers(4))}
        if BY_NAME[cls].resizable:
            o["size"] = list(size)
        objects.append(o)
        # Children: small objects inside containers or on supports.
        if cls in ("box", "bucket", "table", "chair") and rng.random() < 0.8:
            rel = "inside" if cls in ("box", "bucket") else "on"
            if cls == "chair":
                inner = (size[0] * 0.7, size[1] * 0.7)
            elif rel == "inside":
                inner = (size[0] - 2 * CONTAINER_WALL, size[1] - 2 * CONTAINER_WALL)
            else:
                inner = (size[0], size[1])
            k = int(rng.integers(1, 4))
            placed: list[np.ndarray] = []
            for _ in range(k * 4):
                if len(placed) >= k:
                    break
                ccls = SMALL[int(rng.integers(len(SMALL)))]
                cs = BY_NAME[ccls].size
                if rel == "inside" and cs[2] > size[2] * 1.5:
                    continue
                cyaw = float(rng.choice([0.0, math.pi / 2]) + rng.uniform(-0.2, 0.2))
                ex = abs(math.cos(cyaw)) * cs[0] + abs(math.sin(cyaw)) * cs[1]
                ey = abs(math.sin(cyaw)) * cs[0] + abs(math.cos(cyaw)) * cs[1]
                mx, my = inner[0] / 2 - ex / 2 - 0.005, inner[1] / 2 - ey / 2 - 0.005
                if mx <= 0 or my <= 0:
                    continue
                dx, dy = float(rng.uniform(-mx, mx)), float(rng.uniform(-my, my))
                cfp = _rect_corners(dx, dy, cyaw, ex + 0.02, ey + 0.02)
                if any(rects_overlap(cfp, p) for p in placed):
                    continue
                placed.append(cfp)
                objects.append({"id": f"{ccls}_{len(objects)}", "class": ccls, rel: oid,
                                "pose": {"x": dx, "y": dy, "yaw": cyaw}, "variant": int(rng.integers(4))})
    walls = [
        {"id": "wall_s", "type": "wall", "from": [-half, -half], "to": [half, -half]},
        {"id": "wall_n", "type": "wall", "from": [-half, half], "to": [half, half]},
        {"id": "wall_w", "type": "wall", "from": [-half, -half], "to": [-half, half]},
        {"id": "wall_e", "type": "wall", "from": [half, -half], "to": [half, half]},
    ] if env == "indoor" else []
    d = {
        "name": name or f"scene-{seed}",
        "environment": env,
        "bounds": {"min": [bounds[0] - 0.2, bounds[1] - 0.2], "max": [bounds[2] + 0.2, bounds[3] + 0.2]},
        "robot_start": {"x": start[0], "y": start[1]},
        "obstacles": walls,
        "objects": objects,
    }
    return parse_world(Located(d, {}, f"<scene {seed}>"))


@dataclass(frozen=True)
class View:
    camera_pose: Transform  # map <- camera optical
    base_pose: Transform  # map <- base_link
    lighting: float
    target: str  # object id the view was aimed at


def random_view(world: WorldSpec, rng: np.random.Generator, target_index: int | None = None,
                distance: tuple[float, float] = (1.0, 5.5), jitter: bool = True) -> View | None:
    """A robot pose facing one object (random, or ``target_index``) from a random side; None if blocked."""
    from ..sim.camera import camera_in_base

    objs = world.objects
    o = objs[int(rng.integers(len(objs)))] if target_index is None else objs[target_index]
    for _ in range(20):
        d = float(rng.uniform(*distance))
        a = float(rng.uniform(-math.pi, math.pi))
        x, y = o.position[0] + d * math.cos(a), o.position[1] + d * math.sin(a)
        xmin, ymin, xmax, ymax = world.bounds
        if not (xmin + 0.3 < x < xmax - 0.3 and ymin + 0.3 < y < ymax - 0.3):
            continue
        fp = _rect_corners(x, y, 0.0, 0.8, 0.8)
        if any(rects_overlap(fp, p.footprint()) for p in objs if p.parent is None):
            continue
        yaw = math.atan2(o.position[1] - y, o.position[0] - x)
        if jitter:
            yaw += float(rng.normal(0.0, 0.3))
        base = Transform.from_xy_yaw(x, y, yaw)
        cam = base @ camera_in_base()
        if jitter:
            # Small arm/terrain variation: height +-8 cm, pitch and roll a few degrees.
            dz = float(rng.uniform(-0.08, 0.08))
            tilt = Transform((0.0, 0.0, 0.0), quat_from_rpy(float(rng.normal(0, 0.04)), float(rng.normal(0, 0.06)), 0.0))
            cam = Transform((cam.translation[0], cam.translation[1], cam.translation[2] + dz), cam.rotation) @ tilt
        light = float(rng.uniform(0.6, 1.35)) if jitter else 1.0
        return View(cam, base, light, o.id)
    return None
