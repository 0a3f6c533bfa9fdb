"""World specifications: a documented, validated YAML format a user can write by hand.

See ``docs/worlds.md``. ``load_world(name_or_path)`` returns a ``WorldSpec`` whose objects are placed
in the map frame (children inside or on a parent get their height from the parent) and whose
ground-truth relations (inside, on, near) are derived from parent links and geometry.
Every error names the file, the line and the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..classes import BY_NAME, CLASS_NAMES, CONTAINERS, SUPPORTS
from ..errors import WorldSpecError
from ..messages import WorldHypothesis, WorldObject, WorldRelation
from ..transforms import Transform
from ..yamlpos import Located, YAMLTooLarge, bundled_or_path, load_located, read_text_bounded

FORMAT = "aptk-world/1"
BUNDLED_DIR = Path(__file__).parent / "worlds"
DEFAULT_RANGE = {"indoor": 4.5, "outdoor": 7.0}
CONTAINER_WALL = 0.02  # wall and floor thickness of open containers, metres
NEAR_DISTANCE = 1.0  # centre-to-centre horizontal distance below which two objects are "near"
VARIANTS = 4  # colour variants per class
# Size limits: every map over a world is a grid of its bounds (planning and semantic map), and
# validation work grows with the objects.
GRID_RESOLUTION_M = 0.1
MAX_SIDE_M = 200.0
MAX_SENSING_RANGE_M = 50.0
MAX_ITEMS = 20_000  # objects and obstacles together
MAX_NESTING = 16


@dataclass(frozen=True)
class Pose2D:
    x: float
    y: float
    yaw: float = 0.0

    def transform(self, z: float = 0.0) -> Transform:
        return Transform.from_xy_yaw(self.x, self.y, self.yaw, z)


@dataclass(frozen=True)
class Obstacle:
    """A static obstacle, an oriented box standing on the floor (walls are thin boxes)."""

    id: str
    kind: str  # "wall" or "box"
    x: float
    y: float
    yaw: float
    size: tuple[float, float, float]

    def footprint(self) -> np.ndarray:
        return _rect_corners(self.x, self.y, self.yaw, self.size[0], self.size[1])


@dataclass(frozen=True)
class PlacedObject:
    """An object with its pose resolved in the map frame."""

    id: str
    class_name: str
    position: tuple[float, float, float]  # centre of its bounding box, map frame
    yaw: float
    size: tuple[float, float, float]
    variant: int = 0
    parent: str | None = None
    parent_relation: str | None = None  # "inside" or "on"

    @property
    def base_z(self) -> float:
        return self.position[2] - self.size[2] / 2

    @property
    def top_z(self) -> float:
        return self.position[2] + self.size[2] / 2

    def footprint(self) -> np.ndarray:
        return _rect_corners(self.position[0], self.position[1], self.yaw, self.size[0], self.size[1])


@dataclass(frozen=True)
class Instruction:
    t_s: float
    text: str


@dataclass(frozen=True)
class Task:
    """One command of a world's protocol, with its ground-truth behavior for scoring success."""

    text: str
    behavior: str
    target: str


@dataclass(frozen=True)
class WorldSpec:
    name: str
    environment: str  # "indoor" or "outdoor"
    bounds: tuple[float, float, float, float]  # xmin, ymin, xmax, ymax
    sensing_range: float
    robot_start: Pose2D
    obstacles: tuple[Obstacle, ...]
    objects: tuple[PlacedObject, ...]
    route: tuple[tuple[float, float], ...] = ()
    instructions: tuple[Instruction, ...] = ()
    tasks: tuple[Task, ...] = ()
    description: str = ""
    source: str = ""
    raw: dict = field(default_factory=dict, repr=False, compare=False)

    @cached_property
    def by_id(self) -> dict[str, PlacedObject]:
        return {o.id: o for o in self.objects}

    def object(self, object_id: str) -> PlacedObject:
        try:
            return self.by_id[object_id]
        except KeyError:
            raise WorldSpecError(f"world {self.name!r} has no object {object_id!r}") from None

    def relations(self) -> list[tuple[str, str, str]]:
        """Ground-truth relations (subject id, relation, reference id): inside, on, near."""
        out: list[tuple[str, str, str]] = []
        for o in self.objects:
            if o.parent:
                out.append((o.id, o.parent_relation or "inside", o.parent))
        linked = {(o.id, o.parent) for o in self.objects if o.parent}
        # centres binned in NEAR_DISTANCE cells: a near pair lies in neighbouring cells (linear, not quadratic)
        cells: dict[tuple[int, int], list[int]] = {}
        key = [(math.floor(o.position[0] / NEAR_DISTANCE), math.floor(o.position[1] / NEAR_DISTANCE)) for o in self.objects]
        for j, k in enumerate(key):
            cells.setdefault(k, []).append(j)
        for i, a in enumerate(self.objects):
            cx, cy = key[i]
            cand = sorted(j for dx in (-1, 0, 1) for dy in (-1, 0, 1) for j in cells.get((cx + dx, cy + dy), ()))
            for j in cand:
                b = self.objects[j]
                if a.id == b.id or (a.id, b.id) in linked or (b.id, a.id) in linked:
                    continue
                d = math.hypot(a.position[0] - b.position[0], a.position[1] - b.position[1])
                if d < NEAR_DISTANCE:
                    out.append((a.id, "near", b.id))
        return out

    def to_hypothesis(self, robot_pose: Transform | None = None) -> WorldHypothesis:
        """The world seen in full, as the behavior model grounds in it (corpus contexts, evaluation)."""
        objs = tuple(WorldObject(o.id, o.class_name, o.position, o.size, o.yaw) for o in self.objects)
        rels = tuple(WorldRelation(s, r, t) for s, r, t in self.relations())
        pose = robot_pose if robot_pose is not None else self.robot_start.transform()
        return WorldHypothesis(objs, rels, 1.0, pose)

    def to_dict(self) -> dict:
        return self.raw


def _rect_corners(x: float, y: float, yaw: float, sx: float, sy: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    half = np.array([[sx, sy], [-sx, sy], [-sx, -sy], [sx, -sy]]) / 2
    rot = np.array([[c, -s], [s, c]])
    return half @ rot.T + np.array([x, y])


def rects_overlap(a: np.ndarray, b: np.ndarray, margin: float = 1e-6) -> bool:
    """Separating-axis test for two convex quadrilaterals given as (4, 2) corner arrays."""
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            n = np.linalg.norm(axis)
            if n == 0:
                continue
            axis /= n
            pa, pb = a @ axis, b @ axis
            if pa.max() <= pb.min() + margin or pb.max() <= pa.min() + margin:
                return False
    return True


class FootprintIndex:
    """Footprints binned in a uniform grid by their bounding boxes: ``near(fp)`` gives the keys of
    those whose boxes share a cell with ``fp``'s, in insertion order. Footprints over many cells
    (long walls) are kept aside and always returned."""

    CELL = 2.0  # metres
    MAX_CELLS = 64

    def __init__(self) -> None:
        self.cells: dict[tuple[int, int], list[int]] = {}
        self.big: list[int] = []

    def _span(self, box: tuple[float, float, float, float]) -> tuple[int, int, int, int]:
        c = self.CELL
        return math.floor(box[0] / c), math.floor(box[1] / c), math.floor(box[2] / c), math.floor(box[3] / c)

    def add(self, key: int, box: tuple[float, float, float, float]) -> None:
        i0, j0, i1, j1 = self._span(box)
        if (i1 - i0 + 1) * (j1 - j0 + 1) > self.MAX_CELLS:
            self.big.append(key)
            return
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                self.cells.setdefault((i, j), []).append(key)

    def near(self, box: tuple[float, float, float, float]) -> list[int]:
        i0, j0, i1, j1 = self._span(box)
        if (i1 - i0 + 1) * (j1 - j0 + 1) > self.MAX_CELLS:  # a big query: every key
            found = {k for v in self.cells.values() for k in v}
        else:
            found = {k for i in range(i0, i1 + 1) for j in range(j0, j1 + 1) for k in self.cells.get((i, j), ())}
        found.update(self.big)
        return sorted(found)


def _box(fp: np.ndarray) -> tuple[float, float, float, float]:
    """Axis-aligned bounding box (xmin, ymin, xmax, ymax) of a footprint."""
    xs, ys = fp[:, 0].tolist(), fp[:, 1].tolist()
    return min(xs), min(ys), max(xs), max(ys)


def _boxes_meet(a: tuple, b: tuple) -> bool:
    return a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]


class _Checker:
    """Reads plain YAML data into typed values, raising errors that name file, line and field."""

    def __init__(self, loc: Located) -> None:
        self.loc = loc

    def fail(self, path: tuple, msg: str) -> None:
        raise WorldSpecError(f"{self.loc.where(path)}: {msg}")

    def get(self, d: Any, path: tuple, key: str, kind, default: Any = ...):
        if not isinstance(d, dict):
            self.fail(path, f"expected a mapping, got {type(d).__name__}")
        if key not in d:
            if default is ...:
                self.fail(path, f"missing required field '{key}'")
            return default
        return self.value(d[key], path + (key,), kind)

    def value(self, v: Any, path: tuple, kind):
        if kind is float:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                self.fail(path, f"expected a number, got {v!r}")
            return float(v)
        if kind is int:
            if isinstance(v, bool) or not isinstance(v, int):
                self.fail(path, f"expected an integer, got {v!r}")
            return v
        if kind is str:
            if not isinstance(v, str) or not v:
                self.fail(path, f"expected a non-empty string, got {v!r}")
            return v
        if kind is list:
            if not isinstance(v, list):
                self.fail(path, f"expected a list, got {type(v).__name__}")
            return v
        if kind is dict:
            if not isinstance(v, dict):
                self.fail(path, f"expected a mapping, got {type(v).__name__}")
            return v
        if isinstance(kind, tuple) and kind[0] == "vec":
            n = kind[1]
            if not isinstance(v, list) or len(v) != n:
                self.fail(path, f"expected a list of {n} numbers, got {v!r}")
            return tuple(self.value(x, path + (i,), float) for i, x in enumerate(v))
        raise AssertionError(kind)

    def no_unknown(self, d: dict, path: tuple, known: set[str]) -> None:
        for k in d:
            if k not in known:
                self.fail(path + (k,), f"unknown field '{k}'; known fields are {sorted(known)}")


def _pose(ck: _Checker, d: Any, path: tuple, *, required: bool = True) -> Pose2D:
    if d is None and not required:
        return Pose2D(0.0, 0.0, 0.0)
    ck.value(d, path, dict)
    ck.no_unknown(d, path, {"x", "y", "yaw"})
    default = ... if required else 0.0
    return Pose2D(ck.get(d, path, "x", float, default), ck.get(d, path, "y", float, default), ck.get(d, path, "yaw", float, 0.0))


_TOP_KEYS = {"format", "name", "description", "environment", "bounds", "sensing_range", "robot_start", "obstacles",
             "objects", "route", "instructions", "tasks"}


def parse_world(loc: Located) -> WorldSpec:
    """A checked ``WorldSpec`` from parsed YAML: header, obstacles, objects placed on their parents,
    the floor checked for overlaps, then route, instructions and tasks. Errors name file, line, field."""
    ck = _Checker(loc)
    d = loc.data
    if not isinstance(d, dict):
        ck.fail((), "a world file must be a mapping with name, environment, bounds, robot_start and objects")
    ck.no_unknown(d, (), _TOP_KEYS)
    name, env, bounds, rng, start = _header(ck, d)
    ids: dict[str, tuple] = {}

    def claim(i: str, path: tuple) -> None:
        if i in ids:
            ck.fail(path, f"duplicate id {i!r} (first used at {loc.where(ids[i])})")
        ids[i] = path

    obstacles = _obstacles(ck, d, claim)
    specs, paths = _object_specs(ck, d, claim, n_obstacles=len(obstacles))
    placed = _place_all(ck, specs, paths)
    objects = tuple(placed[oid] for oid in specs)
    _check_floor(ck, objects, obstacles, paths, bounds, start)
    route = _route(ck, d, bounds)
    instructions = _instructions(ck, d)
    tasks = _tasks(ck, d, placed)
    return WorldSpec(
        name, env, bounds, rng, start, tuple(obstacles), objects, tuple(route), tuple(instructions), tuple(tasks),
        str(d.get("description", "")), loc.source, d,
    )


def _inside(bounds: tuple[float, float, float, float], x: float, y: float) -> bool:
    return bounds[0] <= x <= bounds[2] and bounds[1] <= y <= bounds[3]


def check_bounds(bounds: tuple[float, float, float, float]) -> str | None:
    """Why ``bounds`` cannot be a map area (None when they can): every grid over them is allocated."""
    w, h = bounds[2] - bounds[0], bounds[3] - bounds[1]
    if not (w > 0 and h > 0):
        return f"min ({bounds[0]}, {bounds[1]}) must be below max ({bounds[2]}, {bounds[3]}) on both axes"
    if max(w, h) > MAX_SIDE_M:
        return (f"the area is {w:g} x {h:g} m; each side may be at most {MAX_SIDE_M:g} m "
                f"(the maps over it are grids of {GRID_RESOLUTION_M} m cells)")
    return None


def _header(ck: _Checker, d: dict):
    fmt = ck.get(d, (), "format", str, FORMAT)
    if fmt != FORMAT:
        ck.fail(("format",), f"unsupported format {fmt!r}; this version reads {FORMAT!r}")
    name = ck.get(d, (), "name", str)
    env = ck.get(d, (), "environment", str)
    if env not in DEFAULT_RANGE:
        ck.fail(("environment",), f"must be 'indoor' or 'outdoor', got {env!r}")
    b = ck.get(d, (), "bounds", dict)
    ck.no_unknown(b, ("bounds",), {"min", "max"})
    bmin = ck.get(b, ("bounds",), "min", ("vec", 2))
    bmax = ck.get(b, ("bounds",), "max", ("vec", 2))
    bounds = (bmin[0], bmin[1], bmax[0], bmax[1])
    why = check_bounds(bounds)
    if why:
        ck.fail(("bounds",), why)
    rng = ck.get(d, (), "sensing_range", float, DEFAULT_RANGE[env])
    if not 0 < rng <= MAX_SENSING_RANGE_M:
        ck.fail(("sensing_range",), f"must be positive and at most {MAX_SENSING_RANGE_M:g} m, got {rng}")
    start = _pose(ck, ck.get(d, (), "robot_start", dict), ("robot_start",))
    if not _inside(bounds, start.x, start.y):
        ck.fail(("robot_start",), f"({start.x}, {start.y}) lies outside the bounds")
    return name, env, bounds, rng, start


def _obstacle(ck: _Checker, od: Any, p: tuple, claim) -> Obstacle:
    ck.value(od, p, dict)
    oid = ck.get(od, p, "id", str)
    claim(oid, p + ("id",))
    kind = ck.get(od, p, "type", str)
    if kind == "wall":
        ck.no_unknown(od, p, {"id", "type", "from", "to", "thickness", "height"})
        a = ck.get(od, p, "from", ("vec", 2))
        bb = ck.get(od, p, "to", ("vec", 2))
        th = ck.get(od, p, "thickness", float, 0.1)
        h = ck.get(od, p, "height", float, 1.2)
        length = math.hypot(bb[0] - a[0], bb[1] - a[1])
        if length <= 0 or th <= 0 or h <= 0:
            ck.fail(p, "a wall needs distinct ends and positive thickness and height")
        yaw = math.atan2(bb[1] - a[1], bb[0] - a[0])
        return Obstacle(oid, "wall", (a[0] + bb[0]) / 2, (a[1] + bb[1]) / 2, yaw, (length + th, th, h))
    if kind == "box":
        ck.no_unknown(od, p, {"id", "type", "pose", "size"})
        pose = _pose(ck, ck.get(od, p, "pose", dict), p + ("pose",))
        size = ck.get(od, p, "size", ("vec", 3))
        if min(size) <= 0:
            ck.fail(p + ("size",), "sizes must be positive")
        return Obstacle(oid, "box", pose.x, pose.y, pose.yaw, size)
    ck.fail(p + ("type",), f"obstacle type must be 'wall' or 'box', got {kind!r}")
    raise AssertionError  # fail raised


def _obstacles(ck: _Checker, d: dict, claim) -> list[Obstacle]:
    """Obstacles in file order; boxes may not overlap another obstacle (walls may meet walls)."""
    raw = ck.get(d, (), "obstacles", list, [])
    if len(raw) > MAX_ITEMS:
        ck.fail(("obstacles",), f"{len(raw)} obstacles; at most {MAX_ITEMS} are allowed")
    obstacles: list[Obstacle] = []
    paths: list[tuple] = []
    fps: list[np.ndarray] = []
    boxes: list[tuple] = []
    index = FootprintIndex()
    for i, od in enumerate(raw):
        p = ("obstacles", i)
        obs = _obstacle(ck, od, p, claim)
        fp = obs.footprint()
        box = _box(fp)
        for j in index.near(box):
            other = obstacles[j]
            if "box" in (obs.kind, other.kind) and _boxes_meet(box, boxes[j]) and rects_overlap(fp, fps[j]):
                ck.fail(p, f"obstacle {obs.id!r} overlaps obstacle {other.id!r} ({ck.loc.where(paths[j])})")
        index.add(len(obstacles), box)
        obstacles.append(obs)
        paths.append(p)
        fps.append(fp)
        boxes.append(box)
    return obstacles


def _object_specs(ck: _Checker, d: dict, claim, *, n_obstacles: int) -> tuple[dict[str, dict], dict[str, tuple]]:
    raw_objs = ck.get(d, (), "objects", list)
    if len(raw_objs) + n_obstacles > MAX_ITEMS:
        ck.fail(("objects",), f"{len(raw_objs)} objects and {n_obstacles} obstacles; at most {MAX_ITEMS} in all are allowed")
    specs: dict[str, dict] = {}
    paths: dict[str, tuple] = {}
    for i, od in enumerate(raw_objs):
        p = ("objects", i)
        ck.value(od, p, dict)
        ck.no_unknown(od, p, {"id", "class", "pose", "size", "variant", "inside", "on"})
        oid = ck.get(od, p, "id", str)
        claim(oid, p + ("id",))
        cls = ck.get(od, p, "class", str)
        if cls not in BY_NAME:
            ck.fail(p + ("class",), f"unknown class {cls!r}; classes are {', '.join(CLASS_NAMES)}")
        parent_rel = None
        parent = None
        for rel in ("inside", "on"):
            if rel in od:
                if parent is not None:
                    ck.fail(p + (rel,), "an object is either inside or on one parent, not both")
                parent, parent_rel = ck.get(od, p, rel, str), rel
        pose = _pose(ck, od.get("pose"), p + ("pose",), required=parent is None)
        if "size" in od:
            if not BY_NAME[cls].resizable:
                resizable = sorted(c for c in CLASS_NAMES if BY_NAME[c].resizable)
                ck.fail(p + ("size",), f"class {cls!r} has a fixed size {BY_NAME[cls].size}; only {resizable} take a size")
            size = ck.get(od, p, "size", ("vec", 3))
            if min(size) <= 0.05:
                ck.fail(p + ("size",), "sizes must be above 0.05 m")
        else:
            size = BY_NAME[cls].size
        variant = ck.get(od, p, "variant", int, 0)
        if not 0 <= variant < VARIANTS:
            ck.fail(p + ("variant",), f"colour variant must be in 0..{VARIANTS - 1}, got {variant}")
        specs[oid] = {"class": cls, "pose": pose, "size": tuple(size), "variant": variant, "parent": parent, "rel": parent_rel}
        paths[oid] = p
    return specs, paths


def _place_all(ck: _Checker, specs: dict[str, dict], paths: dict[str, tuple]) -> dict[str, PlacedObject]:
    """Objects in the map frame: children inside or on a parent take their height and yaw from it."""
    placed: dict[str, PlacedObject] = {}

    def place(oid: str, chain: tuple[str, ...]) -> PlacedObject:
        if oid in placed:
            return placed[oid]
        s = specs[oid]
        p = paths[oid]
        if s["parent"] is None:
            pos = (s["pose"].x, s["pose"].y, s["size"][2] / 2)
            obj = PlacedObject(oid, s["class"], pos, s["pose"].yaw, s["size"], s["variant"])
        else:
            par_id, rel = s["parent"], s["rel"]
            if par_id not in specs:
                ck.fail(p + (rel,), f"parent {par_id!r} is not an object id of this world")
            if par_id in chain:
                ck.fail(p + (rel,), f"placement cycle: {' -> '.join(chain + (oid, par_id))}")
            if len(chain) > MAX_NESTING:
                ck.fail(p + (rel,), f"objects nest more than {MAX_NESTING} deep")
            par_cls = specs[par_id]["class"]
            if rel == "inside" and par_cls not in CONTAINERS:
                ck.fail(p + (rel,), f"{par_id!r} is a {par_cls}, not a container; objects can be inside {sorted(CONTAINERS)}")
            if rel == "on" and par_cls not in SUPPORTS:
                ck.fail(p + (rel,), f"{par_id!r} is a {par_cls}; objects can be on {sorted(SUPPORTS)}")
            par = place(par_id, chain + (oid,))
            obj = _place_child(ck, oid, s, p, par, rel)
        placed[oid] = obj
        return obj

    for oid in specs:
        place(oid, ())
    return placed


def _place_child(ck: _Checker, oid: str, s: dict, p: tuple, par: PlacedObject, rel: str) -> PlacedObject:
    c, sn = math.cos(par.yaw), math.sin(par.yaw)
    dx, dy = s["pose"].x, s["pose"].y
    x = par.position[0] + c * dx - sn * dy
    y = par.position[1] + sn * dx + c * dy
    if rel == "inside":
        z = par.base_z + CONTAINER_WALL + s["size"][2] / 2
        inner = (par.size[0] - 2 * CONTAINER_WALL, par.size[1] - 2 * CONTAINER_WALL)
    else:
        z = par.top_z + s["size"][2] / 2
        inner = (par.size[0], par.size[1])
    yaw_rel = s["pose"].yaw
    ex = abs(math.cos(yaw_rel)) * s["size"][0] + abs(math.sin(yaw_rel)) * s["size"][1]
    ey = abs(math.sin(yaw_rel)) * s["size"][0] + abs(math.cos(yaw_rel)) * s["size"][1]
    if abs(dx) + ex / 2 > inner[0] / 2 + 1e-6 or abs(dy) + ey / 2 > inner[1] / 2 + 1e-6:
        ck.fail(p + ("pose",), f"{oid!r} ({s['class']}, {ex:.2f} x {ey:.2f} m) does not fit {rel} {par.id!r} at offset ({dx}, {dy})")
    return PlacedObject(oid, s["class"], (x, y, z), par.yaw + yaw_rel, s["size"], s["variant"], par.id, rel)


def _check_floor(ck: _Checker, objects: tuple[PlacedObject, ...], obstacles: list[Obstacle], paths: dict[str, tuple],
                 bounds, start: Pose2D) -> None:
    """Objects on the floor lie inside the bounds and overlap no obstacle, no other floor object and
    not the robot's start footprint (candidates from a spatial index: linear, not quadratic)."""
    floor = [o for o in objects if o.parent is None]
    obs_fps = [obs.footprint() for obs in obstacles]
    obs_boxes = [_box(fp) for fp in obs_fps]
    obstacle_index = FootprintIndex()
    for j, box in enumerate(obs_boxes):
        obstacle_index.add(j, box)
    fps = [o.footprint() for o in floor]
    boxes = [_box(fp) for fp in fps]
    for o, fp, box in zip(floor, fps, boxes):
        p = paths[o.id]
        if not (bounds[0] <= box[0] and box[2] <= bounds[2] and bounds[1] <= box[1] and box[3] <= bounds[3]):
            ck.fail(p + ("pose",), f"{o.id!r} extends outside the bounds")
        for j in obstacle_index.near(box):
            if _boxes_meet(box, obs_boxes[j]) and rects_overlap(fp, obs_fps[j]):
                ck.fail(p + ("pose",), f"{o.id!r} overlaps obstacle {obstacles[j].id!r}")
    floor_index = FootprintIndex()
    for i, b in enumerate(floor):
        for j in floor_index.near(boxes[i]):
            if _boxes_meet(boxes[i], boxes[j]) and rects_overlap(fps[j], fps[i]):
                ck.fail(paths[b.id] + ("pose",), f"{b.id!r} overlaps {floor[j].id!r} ({ck.loc.where(paths[floor[j].id])})")
        floor_index.add(i, boxes[i])
    robot = _rect_corners(start.x, start.y, start.yaw, 1.0, 0.7)
    rbox = _box(robot)
    for j in floor_index.near(rbox):
        if _boxes_meet(rbox, boxes[j]) and rects_overlap(fps[j], robot):
            ck.fail(("robot_start",), f"the robot's footprint at the start overlaps {floor[j].id!r}")


def _route(ck: _Checker, d: dict, bounds) -> list[tuple[float, float]]:
    route = []
    for i, wp in enumerate(ck.get(d, (), "route", list, [])):
        x, y = ck.value(wp, ("route", i), ("vec", 2))
        if not _inside(bounds, x, y):
            ck.fail(("route", i), f"waypoint ({x}, {y}) lies outside the bounds")
        route.append((x, y))
    return route


def _instructions(ck: _Checker, d: dict) -> list[Instruction]:
    out = []
    for i, it in enumerate(ck.get(d, (), "instructions", list, [])):
        p = ("instructions", i)
        ck.value(it, p, dict)
        ck.no_unknown(it, p, {"t", "text"})
        t = ck.get(it, p, "t", float)
        if t < 0:
            ck.fail(p + ("t",), "times must be non-negative seconds from the start")
        out.append(Instruction(t, ck.get(it, p, "text", str)))
    return out


def _tasks(ck: _Checker, d: dict, placed: dict[str, PlacedObject]) -> list[Task]:
    out = []
    for i, it in enumerate(ck.get(d, (), "tasks", list, [])):
        p = ("tasks", i)
        ck.value(it, p, dict)
        ck.no_unknown(it, p, {"text", "behavior", "target"})
        beh = ck.get(it, p, "behavior", str)
        if beh not in ("navigate", "retrieve", "pickup"):
            ck.fail(p + ("behavior",), f"behavior must be navigate, retrieve or pickup, got {beh!r}")
        tgt = ck.get(it, p, "target", str)
        if tgt not in placed:
            ck.fail(p + ("target",), f"target {tgt!r} is not an object id of this world")
        out.append(Task(ck.get(it, p, "text", str), beh, tgt))
    return out


def parse_world_text(text: str, source: str = "<world>") -> WorldSpec:
    try:
        loc = load_located(text, source)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"{source}:{mark.line + 1}" if mark else source
        raise WorldSpecError(f"{where}: not valid YAML: {getattr(e, 'problem', e)}") from None
    return parse_world(loc)


def bundled_worlds() -> list[str]:
    return sorted(p.stem for p in BUNDLED_DIR.glob("*.yaml"))


def load_world(name_or_path: str | Path) -> WorldSpec:
    """Load a bundled world by name, or a world file by path."""
    s = str(name_or_path)
    path = bundled_or_path(s, BUNDLED_DIR)
    if not path.is_file():
        raise WorldSpecError(f"no world {s!r}: not a file, and the bundled worlds are {', '.join(bundled_worlds()) or 'none'}")
    try:
        text = read_text_bounded(path)
    except YAMLTooLarge as e:
        raise WorldSpecError(f"{path}: {e.problem}") from None
    except UnicodeDecodeError as e:
        raise WorldSpecError(f"{path}: not a UTF-8 text file ({e.reason} at byte {e.start})") from None
    return parse_world_text(text, str(path))
