"""Random worlds of the two experiment kinds, placed so the task stays solvable (for sweeps).

``generate_world(seed, template)`` samples a world with the structure of the bundled one:

* indoor (about 8 x 8 m, 24 objects): a nearer box visible from the start holding other things but
  no ball; the ball's box out of view from the start (checked by rendering the start view); a box
  with the crackers box visible from the start; tables with things on them, a bucket with something
  inside, the rest on the floor;
* outdoor (about 20 x 20 m, 9 objects, a few rocks): a visible box without the ball, the ball's box
  out of view, a crackers box on the ground, a few others;
* indoor-rooms (2-3 rooms of about 4.5-5.5 x 7-9 m in a row, joined by 1.3-1.6 m doorways): the start,
  the near box and the crackers' box in the first room, the ball's box in the last one;
* indoor-clutter (about 7 x 7 m, 4-6 boxes): besides the near and the crackers' boxes, 1-3 decoy boxes
  with other things inside; the ball's box in a corner or behind a cabinet; many low things on the
  floor (cans, books, fruit, bowls: below the lidar's plane);
* outdoor-far (24-30 x 24-30 m, 3-5 boxes): like outdoor, with decoy boxes and the ball's box far.

Every sample goes through the same validation as a hand-written file and is kept only when a path
exists from the start to a pose beside the ball's box (occupancy grid) and the visibility conditions
hold. The same seed always gives the same world.
"""

from __future__ import annotations

import math

import numpy as np

from ..classes import BY_NAME
from ..errors import WorldSpecError
from ..yamlpos import Located
from .grid import Grid
from .world import FORMAT, VARIANTS, WorldSpec, _rect_corners, parse_world, rects_overlap

TEMPLATES = ("indoor", "outdoor", "indoor-rooms", "indoor-clutter", "outdoor-far")  # append only: seeds index it
ENVIRONMENT = {"indoor": "indoor", "outdoor": "outdoor", "indoor-rooms": "indoor", "indoor-clutter": "indoor",
               "outdoor-far": "outdoor"}
LOW_FLOOR = ("can", "book", "apple", "banana", "bowl", "mug")  # lower than the lidar's 0.30 m plane
DOOR_M = (1.3, 1.6)
APPROACH = 1.7  # base_link distance from the ball's box at the end of the route (camera ~1.2 m)
MAX_ATTEMPTS = 300

SMALL = ("mug", "can", "book", "apple", "banana", "bowl", "bottle", "hammer", "drill")  # fit in a box
ON_TABLE = ("laptop", "mug", "bottle", "bowl", "can", "book", "hammer", "drill", "banana", "apple", "crackers_box")
FLOOR_INDOOR = ("chair", "table", "plant", "barrel", "cone", "bucket", "backpack", "bottle", "can", "mug",
                "book", "laptop", "drill", "hammer", "bowl", "apple", "banana")
FLOOR_OUTDOOR = ("cone", "barrel", "chair", "plant", "backpack", "bucket", "table", "bottle")

COMMANDS = {
    "indoor": [("retrieve the ball inside the box", "retrieve", "ball_1"),
               ("pick up the crackers box inside the box", "pickup", "crackers_1")],
    "outdoor": [("retrieve the ball inside the box", "retrieve", "ball_1"),
                ("go to the crackers box", "navigate", "crackers_1")],
}


def generate_world(seed: int, template: str = "indoor") -> WorldSpec:
    """A random solvable world of ``template`` (``TEMPLATES``); deterministic in ``seed``."""
    if template not in TEMPLATES:
        raise WorldSpecError(f"unknown world template {template!r}; templates are {', '.join(TEMPLATES)}")
    rng = np.random.default_rng([int(seed), TEMPLATES.index(template)])
    source = f"<generated {template} seed={seed}>"
    for attempt in range(MAX_ATTEMPTS):
        d = _Layout(rng, template, seed).build()
        if d is None:
            continue
        try:
            world = parse_world(Located(d, {}, source))
        except WorldSpecError:
            continue
        if _finish(world, d):
            return parse_world(Located(d, {}, source))
    raise WorldSpecError(f"could not generate a solvable {template} world for seed {seed} in {MAX_ATTEMPTS} attempts; try another seed")


class _Layout:
    def __init__(self, rng: np.random.Generator, template: str, seed: int) -> None:
        self.rng = rng
        self.t = template
        self.env = ENVIRONMENT[template]
        self.seed = seed
        self.rects: list[np.ndarray] = []  # floor footprints placed so far, with clearance
        self.objects: list[dict] = []
        self.counts: dict[str, int] = {}

    def _id(self, cls: str) -> str:
        self.counts[cls] = self.counts.get(cls, 0) + 1
        return f"{cls}_{self.counts[cls]}"

    def _r(self, a: float, b: float) -> float:
        return round(float(self.rng.uniform(a, b)), 2)

    def _try_place(self, x: float, y: float, yaw: float, size, clearance: float) -> bool:
        xmin, ymin, xmax, ymax = self.bounds
        fp = _rect_corners(x, y, yaw, size[0] + 2 * clearance, size[1] + 2 * clearance)
        tight = _rect_corners(x, y, yaw, size[0], size[1])
        if tight[:, 0].min() < xmin + 0.15 or tight[:, 0].max() > xmax - 0.15:
            return False
        if tight[:, 1].min() < ymin + 0.15 or tight[:, 1].max() > ymax - 0.15:
            return False
        if any(rects_overlap(fp, r) for r in self.rects):
            return False
        self.rects.append(fp)
        return True

    def _floor(self, cls: str, *, size=None, where=None, clearance: float = 0.3, tries: int = 60, oid: str | None = None) -> dict | None:
        size = tuple(size) if size is not None else BY_NAME[cls].size
        for _ in range(tries):
            x, y = where() if where else (self._r(self.bounds[0] + 0.5, self.bounds[2] - 0.5), self._r(self.bounds[1] + 0.5, self.bounds[3] - 0.5))
            yaw = self._r(-math.pi, math.pi)
            if self._try_place(x, y, yaw, size, clearance):
                o = {"id": oid or self._id(cls), "class": cls, "pose": {"x": x, "y": y, "yaw": yaw},
                     "variant": int(self.rng.integers(VARIANTS))}
                if size != BY_NAME[cls].size:
                    o["size"] = [round(float(s), 2) for s in size]
                self.objects.append(o)
                return o
        return None

    def _child(self, cls: str, parent: dict, rel: str, dx: float, dy: float, oid: str | None = None) -> dict:
        o = {"id": oid or self._id(cls), "class": cls, rel: parent["id"],
             "pose": {"x": round(dx, 2), "y": round(dy, 2), "yaw": self._r(-0.4, 0.4)},
             "variant": int(self.rng.integers(VARIANTS))}
        self.objects.append(o)
        return o

    def _ahead(self, dmin: float, dmax: float, half_angle: float):
        """Sampler of points in view from the start: distance and bearing from the camera."""
        sx, sy, syaw = self.start

        def f():
            d = self.rng.uniform(dmin, dmax)
            a = syaw + self.rng.uniform(-half_angle, half_angle)
            return (round(sx + 0.5 * math.cos(syaw) + d * math.cos(a), 2), round(sy + 0.5 * math.sin(syaw) + d * math.sin(a), 2))

        return f

    def _box_size(self):
        return (self._r(0.5, 0.7), self._r(0.42, 0.55), self._r(0.28, 0.34))

    def build(self) -> dict | None:
        if self.t == "indoor-rooms":
            return self._rooms()
        if self.t == "indoor-clutter":
            return self._clutter()
        if self.t == "outdoor-far":
            return self._far()
        return self._classic()

    # -- the shared pieces -------------------------------------------------------------------------
    def _outer_walls(self, w: float, h: float) -> list[dict]:
        return [
            {"id": "wall_south", "type": "wall", "from": [0.0, 0.0], "to": [w, 0.0], "thickness": 0.1, "height": 1.5},
            {"id": "wall_east", "type": "wall", "from": [w, 0.0], "to": [w, h], "thickness": 0.1, "height": 1.5},
            {"id": "wall_north", "type": "wall", "from": [w, h], "to": [0.0, h], "thickness": 0.1, "height": 1.5},
            {"id": "wall_west", "type": "wall", "from": [0.0, h], "to": [0.0, 0.0], "thickness": 0.1, "height": 1.5},
        ]

    def _cabinet(self, obstacles: list[dict], oid: str, size, where, clearance: float = 0.6, tries: int = 40) -> dict | None:
        for _ in range(tries):
            x, y = where()
            yaw = self._r(-math.pi, math.pi)
            if self._try_place(x, y, yaw, size, clearance):
                o = {"id": oid, "type": "box", "pose": {"x": x, "y": y, "yaw": yaw}, "size": list(size)}
                obstacles.append(o)
                return o
        return None

    def _in(self, x0: float, y0: float, x1: float, y1: float):
        return lambda: (self._r(x0, x1), self._r(y0, y1))

    def _start_view(self, near_d, crackers_in_box: bool) -> bool:
        """The near box (with things, no ball) and the crackers' box (or the crackers box) ahead."""
        near = self._floor("box", size=self._box_size(), where=self._ahead(*near_d, 0.3), oid="box_near")
        if near is None:
            return False
        contents = [str(c) for c in self.rng.choice(["mug", "can", "book", "apple", "bowl"],
                                                    size=2 if self.env == "indoor" else 1, replace=False)]
        for k, c in enumerate(contents):
            self._child(c, near, "inside", (-0.12 if k == 0 else 0.12) if len(contents) > 1 else 0.0, 0.0)
        if crackers_in_box:
            cb = self._floor("box", size=self._box_size(), where=self._ahead(2.5, 4.0, 0.35), oid="box_crackers")
            if cb is None:
                return False
            self._child("crackers_box", cb, "inside", 0.0, 0.0, oid="crackers_1")
            return True
        return self._floor("crackers_box", where=self._ahead(3.0, 8.0, 0.5), oid="crackers_1") is not None

    def _decoys(self, n: int, where=None) -> bool:
        """``n`` more boxes with something other than a ball inside."""
        for i in range(n):
            b = self._floor("box", size=self._box_size(), where=where, oid=f"box_decoy_{i + 1}", clearance=0.35)
            if b is None:
                return False
            self._child(str(self.rng.choice(["mug", "can", "book", "apple", "bowl", "banana"])), b, "inside", 0.0, 0.0)
        return True

    def _fill(self, total: int, classes, where=None) -> bool:
        while len(self.objects) < total:
            if self._floor(str(self.rng.choice(classes)), clearance=0.25, tries=30, where=where) is None:
                return False
        return True

    def _spec(self, w: float, h: float, rng_m: float, obstacles: list[dict]) -> dict:
        sx, sy, syaw = self.start
        cmds = COMMANDS[self.env]
        return {
            "format": FORMAT,
            "name": f"generated-{self.t}-{self.seed}",
            "description": f"generated by aptk sim world --seed {self.seed} --template {self.t}",
            "environment": self.env,
            "bounds": {"min": [0.0, 0.0], "max": [w, h]},
            "sensing_range": rng_m,
            "robot_start": {"x": sx, "y": sy, "yaw": syaw},
            "obstacles": obstacles,
            "objects": self.objects,
            "route": [],
            "instructions": [{"t": 2.0, "text": cmds[0][0]}, {"t": 30.0, "text": cmds[1][0]}],
            "tasks": [{"text": t, "behavior": b, "target": g} for t, b, g in cmds],
        }

    # -- the templates -----------------------------------------------------------------------------
    def _rooms(self) -> dict | None:
        n = int(self.rng.integers(2, 4))
        w, h = round(n * self._r(4.5, 5.5), 2), self._r(7.0, 9.0)
        self.bounds = (0.0, 0.0, w, h)
        self.start = (1.0, self._r(2.0, h - 2.0), self._r(-0.3, 0.3))
        obstacles = self._outer_walls(w, h)
        sx, sy, syaw = self.start
        self.rects.append(_rect_corners(sx, sy, syaw, 1.6, 1.4))
        xs = [round(w * k / n + self._r(-0.3, 0.3), 2) for k in range(1, n)]
        for k, xd in enumerate(xs):
            gap = self._r(*DOOR_M)
            y0 = self._r(1.0, h - 1.0 - gap)
            for j, (a, b) in enumerate(((0.0, y0), (y0 + gap, h))):
                obstacles.append({"id": f"wall_room_{k + 1}_{'ab'[j]}", "type": "wall", "from": [xd, a], "to": [xd, b],
                                  "thickness": 0.1, "height": 1.5})
                self.rects.append(_rect_corners(xd, (a + b) / 2, 0.0, 0.1 + 0.5, b - a))
            self.rects.append(_rect_corners(xd, y0 + gap / 2, 0.0, 2.4, gap))  # the doorway and its approach stay clear
        edges = [0.0] + xs + [w]
        for k in range(n):
            self._cabinet(obstacles, f"cabinet_{k + 1}", [self._r(0.5, 0.8), self._r(1.0, 1.6), self._r(1.0, 1.3)],
                          self._in(edges[k] + 0.8, 0.8, edges[k + 1] - 0.8, h - 0.8))
        if not self._start_view((1.8, 2.8), crackers_in_box=True):
            return None
        last = self._in(edges[-2] + 0.7, 0.7, w - 0.7, h - 0.7)
        ball_box = self._floor("box", size=self._box_size(), oid="box_ball", clearance=0.4, where=last)
        if ball_box is None:
            return None
        self._child("ball", ball_box, "inside", 0.0, 0.0, oid="ball_1")
        if not self._decoys(int(self.rng.integers(0, 2))):
            return None
        table = self._floor("table", size=(self._r(0.8, 1.2), self._r(0.5, 0.7), 0.72))
        if table is not None:
            self._child(str(self.rng.choice([c for c in ON_TABLE if c != "crackers_box"])), table, "on", 0.0, 0.0)
        if not self._fill(20, FLOOR_INDOOR):
            return None
        return self._spec(w, h, 4.5, obstacles)

    def _clutter(self) -> dict | None:
        w, h = self._r(6.5, 7.5), self._r(6.5, 7.5)
        self.bounds = (0.0, 0.0, w, h)
        self.start = (1.0, self._r(2.0, h - 2.0), self._r(-0.3, 0.3))
        obstacles = self._outer_walls(w, h)
        sx, sy, syaw = self.start
        self.rects.append(_rect_corners(sx, sy, syaw, 1.6, 1.4))
        if not self._start_view((1.8, 2.6), crackers_in_box=True):
            return None
        corners = [(x, y) for x in (0.75, w - 0.75) for y in (0.75, h - 0.75) if x > w / 2]  # the far corners
        behind = bool(self.rng.integers(2))
        if behind:  # the ball's box behind a cabinet, seen from the start
            ball_box = self._floor("box", size=self._box_size(), oid="box_ball", clearance=0.4,
                                   where=self._in(w * 0.6, 0.8, w - 0.8, h - 0.8))
            if ball_box is None:
                return None
            bx, by = ball_box["pose"]["x"], ball_box["pose"]["y"]
            a = math.atan2(sy - by, sx - bx)
            cx, cy = round(bx + 1.05 * math.cos(a), 2), round(by + 1.05 * math.sin(a), 2)
            size = [0.5, self._r(1.0, 1.4), self._r(1.0, 1.3)]
            if not self._try_place(cx, cy, a, size, 0.05):
                return None
            obstacles.append({"id": "cabinet_1", "type": "box", "pose": {"x": cx, "y": cy, "yaw": round(a, 3)}, "size": size})
        else:
            cx, cy = corners[int(self.rng.integers(len(corners)))]
            ball_box = self._floor("box", size=self._box_size(), oid="box_ball", clearance=0.4,
                                   where=self._in(cx - 0.15, cy - 0.15, cx + 0.15, cy + 0.15))
            if ball_box is None:
                return None
            self._cabinet(obstacles, "cabinet_1", [self._r(0.5, 0.8), self._r(1.0, 1.6), self._r(1.0, 1.3)],
                          self._in(w * 0.35, 0.8, w - 0.8, h - 0.8))
        self._child("ball", ball_box, "inside", 0.0, 0.0, oid="ball_1")
        corner_spots = [(x, y) for x in (0.7, w - 0.7) for y in (0.7, h - 0.7)]
        spot = iter(self.rng.permutation(len(corner_spots)).tolist())
        n_decoy = int(self.rng.integers(1, 4))
        for i in range(n_decoy):  # decoy boxes in the corners first, then anywhere
            k = next(spot, None)
            where = (lambda c=corner_spots[k]: (round(c[0] + self._r(-0.1, 0.1), 2), round(c[1] + self._r(-0.1, 0.1), 2))) \
                if k is not None else None
            b = self._floor("box", size=self._box_size(), where=where, oid=f"box_decoy_{i + 1}", clearance=0.35, tries=10)
            if b is None and not self._decoys_one(i):
                return None
            if b is not None:
                self._child(str(self.rng.choice(["mug", "can", "book", "apple", "bowl", "banana"])), b, "inside", 0.0, 0.0)
        for _ in range(int(self.rng.integers(5, 8))):  # low things on the floor, below the lidar
            if self._floor(str(self.rng.choice(LOW_FLOOR)), clearance=0.25, tries=30) is None:
                return None
        if not self._fill(22, FLOOR_INDOOR):
            return None
        return self._spec(w, h, 4.5, obstacles)

    def _decoys_one(self, i: int) -> bool:
        b = self._floor("box", size=self._box_size(), oid=f"box_decoy_{i + 1}", clearance=0.35)
        if b is None:
            return False
        self._child(str(self.rng.choice(["mug", "can", "book", "apple", "bowl", "banana"])), b, "inside", 0.0, 0.0)
        return True

    def _far(self) -> dict | None:
        w, h = self._r(24.0, 30.0), self._r(24.0, 30.0)
        self.bounds = (0.0, 0.0, w, h)
        self.start = (2.0, self._r(6.0, h - 6.0), self._r(-0.3, 0.3))
        obstacles: list[dict] = []
        sx, sy, syaw = self.start
        self.rects.append(_rect_corners(sx, sy, syaw, 1.6, 1.4))
        for i in range(int(self.rng.integers(3, 7))):
            self._cabinet(obstacles, f"rock_{i + 1}", [self._r(0.6, 1.6), self._r(0.6, 1.6), self._r(0.5, 1.2)],
                          self._in(w * 0.3, 0.8, w - 0.8, h - 0.8))
        if not self._start_view((2.5, 5.0), crackers_in_box=False):
            return None
        ball_box = self._floor("box", size=self._box_size(), oid="box_ball", clearance=0.4,
                               where=self._in(w * 0.4, 1.0, w - 1.0, h - 1.0))
        if ball_box is None:
            return None
        self._child("ball", ball_box, "inside", 0.0, 0.0, oid="ball_1")
        if not self._decoys(int(self.rng.integers(1, 4))):
            return None
        if not self._fill(14, FLOOR_OUTDOOR):
            return None
        return self._spec(w, h, 7.0, obstacles)

    def _classic(self) -> dict | None:
        rng = self.rng
        if self.t == "indoor":
            w, h = self._r(7.0, 9.0), self._r(7.0, 9.0)
            rng_m = 4.5
            self.bounds = (0.0, 0.0, w, h)
            self.start = (1.0, self._r(2.0, h - 2.0), self._r(-0.3, 0.3))
            obstacles = [
                {"id": "wall_south", "type": "wall", "from": [0.0, 0.0], "to": [w, 0.0], "thickness": 0.1, "height": 1.5},
                {"id": "wall_east", "type": "wall", "from": [w, 0.0], "to": [w, h], "thickness": 0.1, "height": 1.5},
                {"id": "wall_north", "type": "wall", "from": [w, h], "to": [0.0, h], "thickness": 0.1, "height": 1.5},
                {"id": "wall_west", "type": "wall", "from": [0.0, h], "to": [0.0, 0.0], "thickness": 0.1, "height": 1.5},
            ]
            n_cab, total = int(rng.integers(1, 3)), 24
        else:
            w, h = self._r(18.0, 22.0), self._r(18.0, 22.0)
            rng_m = 7.0
            self.bounds = (0.0, 0.0, w, h)
            self.start = (2.0, self._r(5.0, h - 5.0), self._r(-0.3, 0.3))
            obstacles = []
            n_cab, total = int(rng.integers(2, 5)), 9
        sx, sy, syaw = self.start
        self.rects.append(_rect_corners(sx, sy, syaw, 1.6, 1.4))  # keep the start clear
        for i in range(n_cab):
            size = [self._r(0.5, 0.8), self._r(1.0, 1.6), self._r(1.0, 1.3)] if self.t == "indoor" else \
                   [self._r(0.6, 1.6), self._r(0.6, 1.6), self._r(0.5, 1.2)]
            for _ in range(40):
                x, y = self._r(w * 0.35, w - 0.8), self._r(0.8, h - 0.8)
                yaw = self._r(-math.pi, math.pi)
                if self._try_place(x, y, yaw, size, 0.6):
                    obstacles.append({"id": f"{'cabinet' if self.t == 'indoor' else 'rock'}_{i + 1}", "type": "box",
                                      "pose": {"x": x, "y": y, "yaw": yaw}, "size": size})
                    break
        near_d = (1.8, 2.8) if self.t == "indoor" else (2.5, 5.0)
        near = self._floor("box", size=self._box_size(), where=self._ahead(*near_d, 0.3), oid="box_near")
        if near is None:
            return None
        contents = [str(c) for c in rng.choice(["mug", "can", "book", "apple", "bowl"], size=2 if self.t == "indoor" else 1, replace=False)]
        for k, c in enumerate(contents):
            self._child(c, near, "inside", (-0.12 if k == 0 else 0.12) if len(contents) > 1 else 0.0, 0.0)
        if self.t == "indoor":
            cb = self._floor("box", size=self._box_size(), where=self._ahead(2.5, 4.0, 0.35), oid="box_crackers")
            if cb is None:
                return None
            self._child("crackers_box", cb, "inside", 0.0, 0.0, oid="crackers_1")
        else:
            if self._floor("crackers_box", where=self._ahead(3.0, 8.0, 0.5), oid="crackers_1") is None:
                return None
        ball_box = self._floor("box", size=self._box_size(), oid="box_ball", clearance=0.4)
        if ball_box is None:
            return None
        self._child("ball", ball_box, "inside", 0.0, 0.0, oid="ball_1")
        # furniture with things on it, a bucket with something inside, then the floor
        if self.t == "indoor":
            for _ in range(int(rng.integers(1, 3))):
                tsize = (self._r(0.8, 1.2), self._r(0.5, 0.7), 0.72)
                table = self._floor("table", size=tsize)
                if table is None:
                    continue
                n_on = int(rng.integers(1, 4))
                for k in range(n_on):
                    if len(self.objects) >= total:
                        break
                    c = str(rng.choice([c for c in ON_TABLE if c != "crackers_box"]))
                    dx = (k - (n_on - 1) / 2) * tsize[0] / max(n_on, 1) * 0.9
                    self._child(c, table, "on", dx, 0.0)
            bucket = self._floor("bucket")
            if bucket is not None and len(self.objects) < total:
                self._child(str(rng.choice(["apple", "can", "mug", "banana"])), bucket, "inside", 0.0, 0.0)
        floor_classes = FLOOR_INDOOR if self.t == "indoor" else FLOOR_OUTDOOR
        while len(self.objects) < total:
            if self._floor(str(rng.choice(floor_classes)), clearance=0.25, tries=30) is None:
                return None
        return self._spec(w, h, rng_m, obstacles)


def _finish(world: WorldSpec, d: dict) -> bool:
    """Check the visibility conditions and plan the default route; fills ``d['route']`` on success."""
    from .camera import camera_pose_from_base, default_intrinsics
    from .render import Renderer

    r = Renderer(world, default_intrinsics(160, 120), noise=False)
    start = world.robot_start
    vis = r.render(camera_pose_from_base(start.transform())).visible_pixels
    if vis.get("box_ball", 0) or vis.get("ball_1", 0):
        return False
    if vis.get("box_near", 0) < 40:
        return False
    if vis.get("crackers_1" if world.environment == "outdoor" else "box_crackers", 0) < (4 if world.environment == "outdoor" else 30):
        return False
    box = world.object("box_ball")
    near = world.object("box_near")
    if math.dist(box.position[:2], (start.x, start.y)) < math.dist(near.position[:2], (start.x, start.y)) + 1.0:
        return False
    grid = Grid(world)
    prev = grid.search((start.x, start.y))
    if prev is None:
        return False
    best = None
    for k in range(16):
        a = k * math.pi / 8
        g = (box.position[0] + APPROACH * math.cos(a), box.position[1] + APPROACH * math.sin(a))
        pre = (box.position[0] + (APPROACH + 0.4) * math.cos(a), box.position[1] + (APPROACH + 0.4) * math.sin(a))
        if not (grid.free(*g) and grid.free(*pre) and grid.line_free(pre, g)):
            continue
        path = grid.path_from(prev, (start.x, start.y), pre)
        if path is None:
            continue
        length = sum(math.dist(p, q) for p, q in zip(path, path[1:]))
        if best is None or length < best[0]:
            best = (length, path + [g])
    if best is None:
        return False
    length, path = best
    route = [(round(x, 2), round(y, 2)) for x, y in path[1:]]
    if not _drivable(world, route):
        return False
    d["route"] = [list(p) for p in route]
    d["instructions"][1]["t"] = round(2.0 + length / 0.5 + 8.0, 1)
    return True


def _drivable(world: WorldSpec, route: list[tuple[float, float]], max_s: float = 300.0) -> bool:
    """Drive the route with the recorder's follower and exact kinematics: no collision, and it ends."""
    from .record import RouteFollower, RouteSpec
    from .simulator import Simulator

    sim = Simulator(world, noise=False, width=16, height=12)
    follower = RouteFollower(RouteSpec(waypoints=tuple(route)), speed=0.5)
    dt = 0.02  # the recorder's follower runs at the 50 Hz odometry rate
    for _ in range(int(max_s / dt)):
        x, y, yaw = sim._true
        v, w = follower.command(x, y, yaw, dt)
        if follower.done:
            return True
        if not sim.advance(v, w, dt):
            return False
    return False
