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
from ..yamlpos import Located, bundled_or_path, load_located

FORMAT = "aptk-world/1"
BUNDLED_DIR = Path(__file__).parent / "worlds"
DEFAULT_RANGE = {"indoor": 4.5, "outdoor": 7.0}
CONTAINER_WALL = 0.02  # wall and floor thickness of open containers, metres
NEAR_DISTANCE = 1.0  # centre-to-centre horizontal distance below which two objects are "near"
VARIANTS = 4  # colour variants per class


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
        for a in self.objects:
            for b in self.objects:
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


def parse_world(loc: Located) -> WorldSpec:
    ck = _Checker(loc)
    d = loc.data
    if not isinstance(d, dict):
        ck.fail((), "a world file must be a mapping with name, environment, bounds, robot_start and objects")
    ck.no_unknown(
        d, (), {"format", "name", "description", "environment", "bounds", "sensing_range", "robot_start", "obstacles", "objects", "route", "instructions", "tasks"}
    )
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
    if not (bmin[0] < bmax[0] and bmin[1] < bmax[1]):
        ck.fail(("bounds",), f"min {bmin} must be below max {bmax} on both axes")
    bounds = (bmin[0], bmin[1], bmax[0], bmax[1])
    rng = ck.get(d, (), "sensing_range", float, DEFAULT_RANGE[env])
    if rng <= 0:
        ck.fail(("sensing_range",), "must be positive")
    start = _pose(ck, ck.get(d, (), "robot_start", dict), ("robot_start",))

    def inside_bounds(x: float, y: float) -> bool:
        return bounds[0] <= x <= bounds[2] and bounds[1] <= y <= bounds[3]

    if not inside_bounds(start.x, start.y):
        ck.fail(("robot_start",), f"({start.x}, {start.y}) lies outside the bounds")

    ids: dict[str, tuple] = {}

    def claim(i: str, path: tuple) -> None:
        if i in ids:
            ck.fail(path, f"duplicate id {i!r} (first used at {loc.where(ids[i])})")
        ids[i] = path

    obstacles: list[Obstacle] = []
    obstacle_paths: list[tuple] = []
    for i, od in enumerate(ck.get(d, (), "obstacles", list, [])):
        p = ("obstacles", i)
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
            obs = Obstacle(oid, "wall", (a[0] + bb[0]) / 2, (a[1] + bb[1]) / 2, yaw, (length + th, th, h))
        elif kind == "box":
            ck.no_unknown(od, p, {"id", "type", "pose", "size"})
            pose = _pose(ck, ck.get(od, p, "pose", dict), p + ("pose",))
            size = ck.get(od, p, "size", ("vec", 3))
            if min(size) <= 0:
                ck.fail(p + ("size",), "sizes must be positive")
            obs = Obstacle(oid, "box", pose.x, pose.y, pose.yaw, size)
        else:
            ck.fail(p + ("type",), f"obstacle type must be 'wall' or 'box', got {kind!r}")
        for j, other in enumerate(obstacles):
            if "box" in (obs.kind, other.kind) and rects_overlap(obs.footprint(), other.footprint()):
                ck.fail(p, f"obstacle {oid!r} overlaps obstacle {other.id!r} ({loc.where(obstacle_paths[j])})")
        obstacles.append(obs)
        obstacle_paths.append(p)

    raw_objs = ck.get(d, (), "objects", list)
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
                ck.fail(p + ("size",), f"class {cls!r} has a fixed size {BY_NAME[cls].size}; only {sorted(c for c in CLASS_NAMES if BY_NAME[c].resizable)} take a size")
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
            par_cls = specs[par_id]["class"]
            if rel == "inside" and par_cls not in CONTAINERS:
                ck.fail(p + (rel,), f"{par_id!r} is a {par_cls}, not a container; objects can be inside {sorted(CONTAINERS)}")
            if rel == "on" and par_cls not in SUPPORTS:
                ck.fail(p + (rel,), f"{par_id!r} is a {par_cls}; objects can be on {sorted(SUPPORTS)}")
            par = place(par_id, chain + (oid,))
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
                ck.fail(p + ("pose",), f"{oid!r} ({s['class']}, {ex:.2f} x {ey:.2f} m) does not fit {rel} {par_id!r} at offset ({dx}, {dy})")
            obj = PlacedObject(oid, s["class"], (x, y, z), par.yaw + yaw_rel, s["size"], s["variant"], par_id, rel)
        placed[oid] = obj
        return obj

    for oid in specs:
        place(oid, ())
    objects = tuple(placed[oid] for oid in specs)

    floor = [o for o in objects if o.parent is None]
    for o in floor:
        p = paths[o.id]
        if not all(inside_bounds(cx, cy) for cx, cy in o.footprint()):
            ck.fail(p + ("pose",), f"{o.id!r} extends outside the bounds")
        for obs in obstacles:
            if rects_overlap(o.footprint(), obs.footprint()):
                ck.fail(p + ("pose",), f"{o.id!r} overlaps obstacle {obs.id!r}")
    for i, a in enumerate(floor):
        for b in floor[i + 1 :]:
            if rects_overlap(a.footprint(), b.footprint()):
                ck.fail(paths[b.id] + ("pose",), f"{b.id!r} overlaps {a.id!r} ({loc.where(paths[a.id])})")
    for o in floor:
        if rects_overlap(o.footprint(), _rect_corners(start.x, start.y, start.yaw, 1.0, 0.7)):
            ck.fail(("robot_start",), f"the robot's footprint at the start overlaps {o.id!r}")

    route = []
    for i, wp in enumerate(ck.get(d, (), "route", list, [])):
        x, y = ck.value(wp, ("route", i), ("vec", 2))
        if not inside_bounds(x, y):
            ck.fail(("route", i), f"waypoint ({x}, {y}) lies outside the bounds")
        route.append((x, y))
    instructions = []
    for i, it in enumerate(ck.get(d, (), "instructions", list, [])):
        p = ("instructions", i)
        ck.value(it, p, dict)
        ck.no_unknown(it, p, {"t", "text"})
        t = ck.get(it, p, "t", float)
        if t < 0:
            ck.fail(p + ("t",), "times must be non-negative seconds from the start")
        instructions.append(Instruction(t, ck.get(it, p, "text", str)))
    tasks = []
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
        tasks.append(Task(ck.get(it, p, "text", str), beh, tgt))
    return WorldSpec(
        name, env, bounds, rng, start, tuple(obstacles), objects, tuple(route), tuple(instructions), tuple(tasks),
        str(d.get("description", "")), loc.source, d,
    )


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
    return parse_world_text(path.read_text(encoding="utf-8"), str(path))
