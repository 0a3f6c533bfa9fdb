"""The typed messages that move between pipeline stages.

Small frozen dataclasses; times are integer nanoseconds (``*_ns``); poses are ``Transform`` values in
ROS frames (``map``, ``odom``, ``base_link``, camera optical frame). Stages take these and return these.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from functools import cached_property
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from .transforms import Transform

if TYPE_CHECKING:  # planning imports these messages; the annotation alone needs the policy's type
    from .planning.policy import Candidate


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of a camera image (no distortion; RealSense colour is near rectilinear)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def scaled(self, width: int, height: int) -> "CameraIntrinsics":
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(width, height, self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy)


@dataclass(frozen=True)
class LaserScan:
    stamp_ns: int
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: np.ndarray  # float32, inf or nan where no return
    sensor_pose: Transform = Transform()  # base_link <- laser


ArraySource = np.ndarray | Callable[[], np.ndarray]


@dataclass(frozen=True, eq=False)
class Frame:
    """One synchronized perception frame: colour, aligned depth, intrinsics and poses.

    ``rgb`` (H x W x 3 uint8) and ``depth`` (H x W float32 metres, 0 where there is no return) are
    decoded on first access when built from callables, so a dataset can yield frames cheaply.
    """

    stamp_ns: int
    intrinsics: CameraIntrinsics
    camera_pose: Transform  # map <- camera optical frame, as the robot believes it
    base_pose: Transform  # map <- base_link, as the robot believes it
    rgb_source: ArraySource = field(repr=False)
    depth_source: ArraySource = field(repr=False)
    scan: LaserScan | None = field(default=None, repr=False)
    ground_truth: Mapping[str, Any] | None = field(default=None, repr=False)
    index: int = -1
    odom_pose: Transform | None = None  # odom <- base_link (wheel odometry) where the source has it

    @cached_property
    def rgb(self) -> np.ndarray:
        src = self.rgb_source
        return src() if callable(src) else src

    @cached_property
    def depth(self) -> np.ndarray:
        src = self.depth_source
        return src() if callable(src) else src


@dataclass(frozen=True)
class Detection:
    """A 2D detection: class, pixel box (x0, y0, x1, y1), score in [0, 1], and the detector that made it.

    ``p_true`` is the calibrated probability that it is a real object of its class and ``evidence`` the
    log-likelihood ratio one more such detection adds (``toolkit.perception.calibrate``); None when the
    detector has no calibration (then the map reads the score as the probability)."""

    class_name: str
    box: tuple[float, float, float, float]
    score: float
    detector: str = ""
    p_true: float | None = None
    evidence: float | None = None


@dataclass(frozen=True)
class Observation3D:
    """A detection lifted into the map frame with the aligned depth image."""

    class_name: str
    score: float
    centroid: np.ndarray  # (3,) map frame
    extent: np.ndarray  # (3,) axis-aligned size in the map frame
    covariance: np.ndarray  # (3, 3) map frame, grows with range
    stamp_ns: int
    range_m: float
    camera_position: np.ndarray  # (3,) map frame, where it was seen from
    detection: Detection | None = None
    num_points: int = 0


class AnnotationKind(StrEnum):
    """What an annotation says (a ``str``: compares equal to "exists" and "relation")."""

    EXISTS = "exists"
    RELATION = "relation"


class BehaviorType(StrEnum):
    """The behaviors the policy chooses from (a ``str``: compares equal to "navigate", ...)."""

    NAVIGATE = "navigate"
    RETRIEVE = "retrieve"
    PICKUP = "pickup"


@dataclass(frozen=True)
class Annotation:
    """What language implies about the unseen world: ``exists(subject)`` or ``relation(subject, reference)``."""

    kind: str  # an AnnotationKind
    subject: str  # class name
    relation: str | None = None  # one of classes.RELATIONS when kind is RELATION
    reference: str | None = None  # class name when kind is RELATION

    def to_json(self) -> dict:
        if self.kind == AnnotationKind.EXISTS:
            return {"kind": "exists", "class": self.subject}
        return {"kind": "relation", "relation": self.relation, "subject": self.subject, "reference": self.reference}

    @staticmethod
    def from_json(d: Mapping[str, Any]) -> "Annotation":
        if d.get("kind") == AnnotationKind.EXISTS:
            return Annotation(AnnotationKind.EXISTS, str(d["class"]))
        return Annotation(AnnotationKind.RELATION, str(d["subject"]), str(d["relation"]), str(d["reference"]))

    def __str__(self) -> str:
        if self.kind == AnnotationKind.EXISTS:
            return f"exists({self.subject})"
        return f"{self.relation}({self.subject}, {self.reference})"


@dataclass(frozen=True)
class WorldObject:
    """An object in a world model: seen, or hypothesized from language (``is_predicted``)."""

    id: str
    class_name: str
    position: tuple[float, float, float]  # centre, map frame
    size: tuple[float, float, float] = (0.2, 0.2, 0.2)
    yaw: float = 0.0
    is_predicted: bool = False
    class_probability: float = 1.0
    existence: float = 1.0  # P(the object is real) from its detections and misses (mapping, existence)
    detections: int = 0  # frames that detected it (seen objects)


@dataclass(frozen=True)
class WorldRelation:
    subject: str  # object id
    relation: str
    reference: str  # object id


@dataclass(frozen=True)
class WorldHypothesis:
    """One world the behavior model grounds in: a particle's map, or a world spec seen in full."""

    objects: tuple[WorldObject, ...]
    relations: tuple[WorldRelation, ...] = ()
    weight: float = 1.0
    robot_pose: Transform = Transform()
    particle: int = -1

    def object(self, object_id: str) -> WorldObject:
        for o in self.objects:
            if o.id == object_id:
                return o
        raise KeyError(object_id)


@dataclass(frozen=True)
class Behavior:
    """A behavior: type (navigate, retrieve, pickup), target object and a goal pose next to it."""

    type: str  # a BehaviorType
    target: str  # object id
    target_class: str = ""
    probability: float = 1.0
    goal: tuple[float, float, float] | None = None  # x, y, yaw in the map frame
    target_is_predicted: bool = False


@dataclass(frozen=True)
class StepResult:
    """What one pipeline step produced, for sinks (metrics, Rerun, the executive)."""

    stamp_ns: int
    mode: str
    detectors: tuple[str, ...]
    detections: tuple[Detection, ...]
    observations: tuple[Observation3D, ...]
    behavior: Behavior | None
    world_weight: float
    timings_s: Mapping[str, float]
    frame_index: int = -1
    robot_pose: Transform | None = None  # map <- base_link the step worked in (the top particle's estimate)
    observed_from: Transform | None = None  # map <- base_link the observations are in (the frame's pose, scan-matched if on)
    hypotheses: tuple[WorldHypothesis, ...] = ()  # every particle's world, as behavior inference saw it
    candidates: tuple[Candidate, ...] = ()  # the policy's best candidates, best first
    score: float = 0.0  # the chosen candidate's policy score
    detected_objects: int = 0  # objects seen (not language-predicted) in the top world
    predicted_objects: int = 0  # language-hypothesized objects in the top world
    effective_sample_size: float = float("nan")
    grounding_text: str = ""
    worlds: int = 0  # how many worlds behavior inference ran in (one per particle)
