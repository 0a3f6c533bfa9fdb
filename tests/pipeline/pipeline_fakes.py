"""Small stand-ins for the stages, so the pipeline's wiring is tested without trained models.

Each implements its Protocol of ``toolkit.pipeline.stages`` (``test_stages.py`` checks that); the
oracle bank is the toolkit's own ``toolkit.mapping.oracle.TruthBank``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from toolkit.mapping.oracle import RegisteringDataset, RegisteringSim, TruthBank  # noqa: F401  (re-exported)
from toolkit.messages import Annotation, Behavior, CameraIntrinsics, Detection, Frame, Observation3D, WorldHypothesis, WorldObject
from toolkit.transforms import Transform

INTR = CameraIntrinsics(32, 24, 30.0, 30.0, 16.0, 12.0)


@dataclass(frozen=True)
class G:
    text: str
    parse: str
    detectors: tuple
    detector_probability: float
    annotations: tuple
    warnings: tuple = ()


class FakeGrounder:
    """'retrieve the X inside the Y' -> detectors {X, Y}; behaviors: retrieve each object of class X."""

    def ground(self, text=None, tree=None):
        words = text.split()
        x = words[words.index("the") + 1]
        y = words[-1]
        return G(text, f"(S {text})", (x, y), 0.9, (Annotation("exists", x), Annotation("relation", x, "inside", y)))

    def behaviors(self, grounding, world):
        x = grounding.detectors[0]
        objs = [o for o in world.objects if o.class_name == x]
        return [Behavior("retrieve", o.id, o.class_name, 1.0 / len(objs), None, o.is_predicted) for o in objs]


@dataclass(frozen=True)
class D:
    name: str
    classes: tuple
    cost_s: float


class FakeBank:
    def __init__(self, classes=("ball", "box", "mug", "crackers_box", "chair")):
        self.detectors = tuple(D(c, (c,), 0.01) for c in classes)
        self.calls = []

    @property
    def names(self):
        return tuple(d.name for d in self.detectors)

    def detect(self, rgb, names):
        self.calls.append(tuple(names))
        return [Detection(n, (1, 1, 5, 5), 0.9, n) for n in names]

    def size_evidence(self, det, log_ratio):
        return 0.0

    def checked(self, detections, depth, k, camera):
        return list(detections)

    def detection_probability(self, names):
        return {n: 0.7 for n in names}

    def close(self):
        self.closed = True


class FakeLifter:
    def lift(self, frame, detections):
        return [Observation3D(d.class_name, d.score, np.array([2.0, 0.0, 0.1]), np.full(3, 0.2), np.eye(3) * 0.01,
                              frame.stamp_ns, 2.0, np.zeros(3), d) for d in detections]


class FakeMap:
    """Two particles: one with the ball near, one with it far; keeps every observed class."""

    def __init__(self):
        self.keyframes = []
        self.observed = []
        self.annotations = []
        self.reanalyzed = []
        self.given_up = []
        self.taken: list[tuple] = []  # (xy, class) of each take
        self.structure_notes = 0
        self.detection: list[dict] = []  # every set_detection call
        self.pose = Transform()

    def predict(self, odom_pose, stamp_ns):
        self.pose = odom_pose  # perfect odometry: the pose estimate every world carries

    def observe(self, frame, observations, mapped_classes):
        self.observed.append((tuple(o.class_name for o in observations), frozenset(mapped_classes)))
        self.keyframes.append(frame)

    def annotate(self, annotations):
        self.annotations += list(annotations)

    def reanalyze(self, detect_and_lift, classes):
        for f in self.keyframes:
            self.reanalyzed.append(tuple(o.class_name for o in detect_and_lift(f)))
        return 0.25

    def give_up(self, xy, radius=0.6):
        self.given_up.append((tuple(xy), radius))
        return 0

    def take(self, xy, class_name):
        self.taken.append((tuple(float(v) for v in xy), class_name))
        return 1

    def note_structure(self, walls, bounds, resolution):
        self.structure_notes += 1

    def set_detection(self, p_by_class):
        self.detection.append(dict(p_by_class))

    def effective_sample_size(self):
        return 2.0

    def hypotheses(self):
        near = WorldObject("p0", "ball", (2.0, 1.0, 0.1), (0.12, 0.12, 0.12), 0.0, True)
        far = WorldObject("p1", "ball", (7.0, 6.0, 0.1), (0.12, 0.12, 0.12), 0.0, True)
        crackers = WorldObject("obj0", "crackers_box", (3.0, -1.0, 0.1))
        return [WorldHypothesis((near, crackers), weight=0.4, robot_pose=self.pose, particle=0),
                WorldHypothesis((far, crackers), weight=0.6, robot_pose=self.pose, particle=1)]


def frame(i=0, x=0.0, y=0.0, yaw=0.0):
    base = Transform.from_xy_yaw(x, y, yaw)
    return Frame(i * 100_000_000, INTR, base, base, np.zeros((24, 32, 3), np.uint8), np.zeros((24, 32), np.float32), index=i)


class FakeSim:
    """The Simulator contract for a point robot with perfect odometry and blank images."""

    def __init__(self, world, start=(0.5, 0.5, 0.0)):
        self.world = world
        self.clock_ns = 0
        self.x, self.y, self.yaw = start
        self.advanced = 0.0
        self.taken = []

    def take(self, object_id):
        self.taken.append(object_id)
        return True

    @property
    def true_pose(self):
        return Transform.from_xy_yaw(self.x, self.y, self.yaw)

    @property
    def odom_pose(self):
        return self.true_pose

    def advance(self, v, w, dt):
        n = max(1, int(dt / 0.02))
        for _ in range(n):
            h = dt / n
            self.x += v * math.cos(self.yaw) * h
            self.y += v * math.sin(self.yaw) * h
            self.yaw += w * h
        self.clock_ns += int(round(dt * 1e9))
        self.advanced += dt

    def frame(self):
        p = self.true_pose
        return Frame(self.clock_ns, INTR, p, p, np.zeros((24, 32, 3), np.uint8), np.zeros((24, 32), np.float32))


class SeeingMap(FakeMap):
    """One particle: objects of the world within 3 m are seen; the instruction's class is hypothesized
    at the first of ``guesses`` until seen; a guess the robot came within 1.8 m of without seeing the
    object is refuted and the next one taken (the last one stays)."""

    def __init__(self, world, guesses=((3.0, 3.0),)):
        super().__init__()
        self.world = world
        self.guesses = list(guesses)
        self.seen = {}

    @property
    def guess(self):
        return self.guesses[0]

    def observe(self, frame, observations, mapped_classes):
        super().observe(frame, observations, mapped_classes)
        x, y = frame.base_pose.translation[:2]
        for o in self.world.objects:
            if o.class_name in mapped_classes and math.hypot(o.position[0] - x, o.position[1] - y) < 3.0:
                n = self.seen[o.id].detections + 1 if o.id in self.seen else 1  # frames that saw it
                self.seen[o.id] = WorldObject(f"obj_{o.id}", o.class_name, o.position, o.size, detections=n)
        if len(self.guesses) > 1 and math.hypot(self.guess[0] - x, self.guess[1] - y) < 1.8:
            self.guesses.pop(0)

    def hypotheses(self):
        objs = list(self.seen.values())
        for a in self.annotations:
            if a.kind == "exists" and not any(o.class_name == a.subject for o in objs):
                objs.append(WorldObject(f"p_{a.subject}", a.subject, (*self.guess, 0.1), (0.12, 0.12, 0.12), 0.0, True))
        return [WorldHypothesis(tuple(objs), weight=1.0, robot_pose=self.pose, particle=0)]


TINY_WORLD = """
format: aptk-world/1
name: tiny
environment: indoor
bounds: {min: [0.0, 0.0], max: [8.0, 6.0]}
robot_start: {x: 0.8, y: 0.8, yaw: 0.0}
objects:
  - {id: ball_1, class: ball, pose: {x: 6.0, y: 4.5}}
  - {id: box_1, class: box, pose: {x: 2.0, y: 4.5}}
  - {id: crackers_1, class: crackers_box, inside: box_1, pose: {x: 0.0, y: 0.0}}
tasks:
  - {text: retrieve the ball inside the box, behavior: retrieve, target: ball_1}
  - {text: retrieve the crackers_box inside the box, behavior: retrieve, target: crackers_1}
"""


class RuleGrounder:
    """Keyword grounding of the paper's commands: '<verb> the X inside the Y' (stand-in for the DCG models)."""

    def ground(self, text=None, tree=None):
        from toolkit.classes import CLASSES

        t = " " + text.lower() + " "
        found = []
        for c in sorted(CLASSES, key=lambda c: -max(len(w) for w in c.words)):
            for w in c.words:
                i = t.find(" " + w + " ")
                while i >= 0:
                    if not any(a <= i < b for a, b, _ in found):
                        found.append((i, i + len(w) + 1, c.name))
                    i = t.find(" " + w + " ", i + 1)
        found.sort()
        names = list(dict.fromkeys(n for _, _, n in found))
        subj = names[0]
        ann = [Annotation("exists", n) for n in dict.fromkeys(names)]
        if len(names) > 1 and " inside " in t:
            ann.append(Annotation("relation", subj, "inside", names[1]))
        return G(text, f"(S {text})", tuple(dict.fromkeys(names)), 0.95, tuple(ann))

    def behaviors(self, grounding, world):
        t = grounding.text.lower()
        kind = "pickup" if "pick up" in t else "navigate" if "go to" in t else "retrieve"
        subj = grounding.detectors[0]
        rel = next((a for a in grounding.annotations if a.kind == "relation"), None)
        inside = {(r.subject, r.reference) for r in world.relations if r.relation == "inside"}
        cls = {o.id: o.class_name for o in world.objects}
        scores = []
        for o in world.objects:
            if o.class_name != subj:
                continue
            ok = rel is None or any(s == o.id and cls.get(r) == rel.reference for s, r in inside)
            scores.append((o, 1.0 if ok else 0.05))
        z = sum(s for _, s in scores)
        return [Behavior(kind, o.id, o.class_name, s / z, None, o.is_predicted) for o, s in scores]


class FakeDataset:
    """The Dataset contract: ``n`` frames at ``hz`` along +x, instructions at given stamps."""

    def __init__(self, world, n=60, hz=15.0, instructions=((1_000_000_000, "retrieve the ball inside the box"),)):
        self._world, self.n, self.hz = world, n, hz
        self._instr = list(instructions)
        self.decoded = 0

    def __len__(self):
        return self.n

    def world(self):
        return self._world

    def instructions(self):
        return list(self._instr)

    @property
    def duration_ns(self):
        return int((self.n - 1) / self.hz * 1e9)

    def frames(self):
        for i in range(self.n):
            base = Transform.from_xy_yaw(0.8 + 0.02 * i, 0.8, 0.0)

            def rgb():
                self.decoded += 1
                return np.zeros((24, 32, 3), np.uint8)

            yield Frame(int(i / self.hz * 1e9), INTR, base, base, rgb, lambda: np.zeros((24, 32), np.float32), index=i)


def grounder():
    """The trained language models when they are there, else the keyword stand-in."""
    from toolkit.nlu.models import DEFAULT_DIR

    if (DEFAULT_DIR / "behavior.json").is_file():
        from toolkit.nlu.grounder import Grounder

        return Grounder.load()
    return RuleGrounder()


class TruthLifter:
    """Lifts a detection to the true position of the nearest object of its class within 3 m."""

    def __init__(self, world):
        self.world = world

    def lift(self, frame, detections):
        x, y = frame.base_pose.translation[:2]
        out = []
        for d in detections:
            near = [o for o in self.world.objects if o.class_name == d.class_name
                    and math.hypot(o.position[0] - x, o.position[1] - y) < 3.0]
            for o in near[:1]:
                out.append(Observation3D(d.class_name, d.score, np.array(o.position), np.array(o.size), np.eye(3) * 0.01,
                                         frame.stamp_ns, 2.0, np.zeros(3), d))
        return out
