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
from ..sim.shapes import Material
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


def random_scene(seed: int, name: str | None = None, randomize: bool = False) -> WorldSpec:
    """A cluttered world for detector training; the same seed gives the same world.

    ``randomize`` (domain randomization): a rectangular room of random proportions with walls of random
    height and thickness, sometimes a partition or a cut corner, and 1-7 cabinets, crates or pillars
    (rocks outdoors) of random sizes, drawn from a second generator so the plain scenes stay as they were."""
    rng = np.random.default_rng(seed)
    env = "indoor" if rng.random() < 0.75 else "outdoor"
    half = float(rng.uniform(4.0, 6.0))
    bounds = (-half, -half, half, half)
    start = (0.0, 0.0)
    objects: list[dict] = []
    footprints: list[np.ndarray] = [_rect_corners(*start, 0.0, 1.2, 0.9)]
    obstacles: list[dict] = []
    hx = hy = half
    if randomize:
        dr = np.random.default_rng([seed, 7])
        hx, hy = (float(v) for v in dr.uniform(3.0, 7.0, 2))
        bounds = (-hx, -hy, hx, hy)
        obstacles, fps = _random_obstacles(dr, env, hx, hy)
        footprints += fps
    n = int(rng.integers(14, 25))
    tries = 0
    classes = list(FLOOR)
    while len([o for o in objects if "pose" in o and "inside" not in o and "on" not in o]) < n and tries < 400:
        tries += 1
        cls = classes[int(rng.integers(len(classes)))]
        size = _size(cls, rng)
        margin = math.hypot(size[0], size[1]) / 2 + 0.15  # clear of the walls at any yaw
        if randomize:  # clear of walls up to 0.3 m thick
            margin += 0.15
            x, y = rng.uniform(-hx + margin, hx - margin), rng.uniform(-hy + margin, hy - margin)
        else:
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
    ] if env == "indoor" and not randomize else obstacles
    d = {
        "name": name or f"scene-{seed}",
        "environment": env,
        "bounds": {"min": [bounds[0] - 0.2, bounds[1] - 0.2], "max": [bounds[2] + 0.2, bounds[3] + 0.2]},
        "robot_start": {"x": start[0], "y": start[1]},
        "obstacles": walls,
        "objects": objects,
    }
    return parse_world(Located(d, {}, f"<scene {seed}>"))


def _random_obstacles(rng: np.random.Generator, env: str, hx: float, hy: float) -> tuple[list[dict], list[np.ndarray]]:
    """Walls (indoors: random height and thickness, sometimes a partition or a cut corner) and box
    obstacles of random sizes, with their footprints (objects are then placed clear of them)."""
    obs: list[dict] = []
    fps: list[np.ndarray] = []
    if env == "indoor":
        height, thick = float(rng.uniform(1.0, 2.6)), float(rng.uniform(0.06, 0.3))
        corners = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
        cut = float(rng.uniform(1.0, 2.0)) if rng.random() < 0.3 else 0.0
        for k, ((x0, y0), (x1, y1)) in enumerate(zip(corners, corners[1:] + corners[:1])):
            obs.append({"id": f"wall_{k}", "type": "wall", "from": [x0, y0], "to": [x1, y1], "thickness": thick,
                        "height": height})
        if cut:  # a diagonal across one corner (the corner behind it stays empty)
            obs.append({"id": "wall_cut", "type": "wall", "from": [hx - cut, hy], "to": [hx, hy - cut],
                        "thickness": thick, "height": height})
            fps.append(_rect_corners(hx - cut / 2, hy - cut / 2, 0.0, cut + 0.3, cut + 0.3))
        if rng.random() < 0.5:  # a partition from one wall, short of the middle
            x = float(rng.uniform(-hx * 0.6, hx * 0.6))
            length = float(rng.uniform(1.0, hy * 0.8))
            y0 = -hy if rng.random() < 0.5 else hy
            y1 = y0 + (length if y0 < 0 else -length)
            obs.append({"id": "partition", "type": "wall", "from": [x, y0], "to": [x, y1],
                        "thickness": float(rng.uniform(0.05, 0.15)), "height": float(rng.uniform(0.9, height))})
            fps.append(_rect_corners(x, (y0 + y1) / 2, 0.0, 0.5, abs(y1 - y0) + 0.3))
    walls = []
    for w in obs:
        (x0, y0), (x1, y1) = w["from"], w["to"]
        walls.append(_rect_corners((x0 + x1) / 2, (y0 + y1) / 2, math.atan2(y1 - y0, x1 - x0),
                                   math.hypot(x1 - x0, y1 - y0) + w["thickness"], w["thickness"] + 0.02))
    n = int(rng.integers(1, 8))
    for k in range(n * 4):
        if len([o for o in obs if o["type"] == "box"]) >= n:
            break
        sx, sy = float(rng.uniform(0.3, 2.4)), float(rng.uniform(0.3, 1.4))
        sz = float(rng.choice([rng.uniform(0.15, 0.6), rng.uniform(0.6, 1.3), rng.uniform(1.3, 2.3)]))
        if rng.random() < 0.5:  # against a wall, as cabinets stand
            side = int(rng.integers(4))
            yaw = (0.0, math.pi / 2, 0.0, math.pi / 2)[side]
            along = float(rng.uniform(-1.0, 1.0))
            ax, ay = max(0.0, hx - sx / 2 - 0.3), max(0.0, hy - sx / 2 - 0.3)  # room left along the wall
            x, y = ((along * ax, -hy + sy / 2 + 0.2), (hx - sy / 2 - 0.2, along * ay),
                    (along * ax, hy - sy / 2 - 0.2), (-hx + sy / 2 + 0.2, along * ay))[side]
        else:
            yaw = float(rng.uniform(-math.pi, math.pi))
            x, y = float(rng.uniform(-hx + 1.2, hx - 1.2)), float(rng.uniform(-hy + 1.2, hy - 1.2))
        fp = _rect_corners(x, y, yaw, sx + 0.2, sy + 0.2)
        if abs(x) < 1.2 + sx / 2 and abs(y) < 1.2 + sy / 2 or any(rects_overlap(fp, f) for f in fps):
            continue  # keep the start clear
        exact = _rect_corners(x, y, yaw, sx, sy)
        if any(rects_overlap(exact, f) for f in walls) or (np.abs(exact).max(0) > [hx - 0.05, hy - 0.05]).any():
            continue
        fps.append(fp)
        obs.append({"id": f"block_{k}", "type": "box", "pose": {"x": x, "y": y, "yaw": yaw}, "size": [sx, sy, sz]})
    return obs, fps


def random_looks(seed: int, world: WorldSpec) -> tuple[dict[str, Material], tuple[float, float, float]]:
    """Random floor, wall and obstacle materials (some obstacles their own) and a background colour,
    for ``toolkit.sim.render.SceneModel(world, looks)``: the detectors should not learn one room's paint."""
    rng = np.random.default_rng([seed, 11])

    def mat() -> Material:
        a = rng.uniform(0.05, 0.95, 3)
        b = np.clip(a * rng.uniform(0.6, 1.1) if rng.random() < 0.7 else rng.uniform(0.05, 0.95, 3), 0, 1)
        return Material(tuple(float(v) for v in a), tuple(float(v) for v in b), int(rng.integers(10)),
                        float(rng.uniform(0.03, 0.6)))

    looks = {"floor": mat(), "wall": mat(), "obstacle": mat()}
    for ob in world.obstacles:
        if rng.random() < 0.5:
            looks[ob.id] = mat()
    return looks, tuple(float(v) for v in rng.uniform(0.05, 0.95, 3))


@dataclass(frozen=True)
class View:
    camera_pose: Transform  # map <- camera optical
    base_pose: Transform  # map <- base_link
    lighting: float
    target: str  # object id the view was aimed at


def random_view(world: WorldSpec, rng: np.random.Generator, target_index: int | None = None,
                distance: tuple[float, float] = (1.0, 5.5), jitter: bool = True, wide: bool = False) -> View | None:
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
        if wide and any(rects_overlap(fp, ob.footprint()) for ob in world.obstacles):
            continue
        yaw = math.atan2(o.position[1] - y, o.position[0] - x)
        if jitter:
            yaw += float(rng.normal(0.0, 0.3))
        base = Transform.from_xy_yaw(x, y, yaw)
        cam = base @ camera_in_base()
        if jitter:
            # Small arm/terrain variation: height +-8 cm, pitch and roll a few degrees (``wide``, the
            # domain-randomized sets: +-20 cm, about twice the tilt, lighting 0.45-1.6).
            k = 2.5 if wide else 1.0
            dz = float(rng.uniform(-0.08 * k, 0.08 * k))
            kt = 2.0 if wide else 1.0
            tilt = Transform((0.0, 0.0, 0.0), quat_from_rpy(float(rng.normal(0, 0.04 * kt)), float(rng.normal(0, 0.06 * kt)), 0.0))
            cam = Transform((cam.translation[0], cam.translation[1], cam.translation[2] + dz), cam.rotation) @ tilt
        light = (float(rng.uniform(0.45, 1.6)) if wide else float(rng.uniform(0.6, 1.35))) if jitter else 1.0
        return View(cam, base, light, o.id)
    return None
