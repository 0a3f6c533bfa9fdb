"""The stages the pipeline core drives, as Protocols: every method and attribute ``Pipeline`` uses.

The production stages (``nlu.grounder.Grounder``, ``perception.bank.DetectorBank``,
``perception.lift.Lifter``, ``mapping.semantic_map.SemanticMap``, ``pipeline.policies.GoalPolicy``)
satisfy them structurally, and so do the oracle bank (``mapping.oracle.TruthBank``) and the small
stand-ins of the tests (``tests/pipeline/pipeline_fakes.py``). The core calls only what is listed
here: no stage is probed for optional methods.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable, Iterable, Mapping, Protocol, Sequence, Sized, TypeVar, runtime_checkable

import numpy as np

from ..messages import Annotation, Behavior, CameraIntrinsics, Detection, Frame, Observation3D, WorldHypothesis
from ..transforms import Transform

if TYPE_CHECKING:
    from ..planning.policy import Candidate


@runtime_checkable
class Grounding(Protocol):
    """What the language models made of one instruction (``nlu.grounder.Grounding``)."""

    @property
    def text(self) -> str: ...

    @property
    def detectors(self) -> tuple[str, ...]: ...  # classes the perception model asks for

    @property
    def annotations(self) -> tuple[Annotation, ...]: ...  # what the map should hypothesize


G = TypeVar("G", bound=Grounding)


@runtime_checkable
class Grounder(Protocol[G]):
    """Instruction -> grounding (perception classes, annotations); grounding + world -> behaviors.
    Generic in its grounding type: ``behaviors`` takes back what ``ground`` made."""

    def ground(self, text: str | None = None, tree: str | None = None) -> G: ...

    def behaviors(self, grounding: G, world: WorldHypothesis) -> Sequence[Behavior]: ...


class DetectorSpec(Protocol):
    """One detector of a bank, as detector selection sees it."""

    @property
    def name(self) -> str: ...

    @property
    def classes(self) -> tuple[str, ...]: ...

    @property
    def cost_s(self) -> float: ...


@runtime_checkable
class DetectorBank(Protocol):
    """Named detectors with classes and costs; runs a subset of them on one image."""

    @property
    def detectors(self) -> Sequence[DetectorSpec]: ...

    @property
    def names(self) -> tuple[str, ...]: ...

    def detect(self, rgb: np.ndarray, names: Sequence[str]) -> list[Detection]: ...

    def size_evidence(self, det: Detection, log_ratio: float) -> float: ...  # 0.0 without a calibration

    # the detections of one frame the depth check keeps (camera: 4x4 map <- optical frame); all without one
    def checked(self, detections: Sequence[Detection], depth: np.ndarray, k: CameraIntrinsics,
                camera: np.ndarray) -> list[Detection]: ...

    # per class the named detectors cover, P(they find a visible object of it); classes without a measure left out
    def detection_probability(self, names: Sequence[str]) -> dict[str, float]: ...

    def close(self) -> None: ...


@runtime_checkable
class Lifter(Protocol):
    """2D detections + the frame's aligned depth -> 3D observations in the map frame."""

    def lift(self, frame: Frame, detections: Sequence[Detection]) -> list[Observation3D]: ...


DetectAndLift = Callable[[Frame], list[Observation3D]]


@runtime_checkable
class WorldModel(Protocol):
    """The semantic map: odometry, observations and annotations in; one world per particle out.

    Each ``WorldHypothesis`` carries the robot's pose in that world (``robot_pose``): the pipeline
    localizes with the top world's."""

    @property
    def keyframes(self) -> Sized: ...  # the stored past frames re-analysis runs over

    def predict(self, odom_pose: Transform, stamp_ns: int) -> None: ...

    def observe(self, frame: Frame, observations: Sequence[Observation3D], mapped_classes: Iterable[str]) -> None: ...

    def set_detection(self, p_by_class: Mapping[str, float]) -> None: ...  # per class: P(the running detectors find it)

    def annotate(self, annotations: Iterable[Annotation]) -> None: ...

    def reanalyze(self, detect_and_lift: DetectAndLift, classes: Iterable[str]) -> float: ...  # seconds spent

    def give_up(self, xy: Sequence[float], radius: float = 0.6) -> int: ...

    def take(self, xy: Sequence[float], class_name: str) -> int: ...  # the arm took it from there

    def note_structure(self, walls: np.ndarray, bounds: Sequence[float], resolution: float) -> None: ...

    def hypotheses(self) -> list[WorldHypothesis]: ...

    def effective_sample_size(self) -> float: ...


PerWorld = Sequence[tuple[WorldHypothesis, Sequence[Behavior]]]


@runtime_checkable
class Policy(Protocol):
    """Behaviors of every world -> the chosen one, with a reachable goal.

    ``infers_behaviors`` False: the pipeline skips behavior inference and hands ``choose`` nothing
    (``NullPolicy``, for tools that only map)."""

    @property
    def infers_behaviors(self) -> bool: ...

    def choose(self, per_world: PerWorld, robot: Transform,
               top: WorldHypothesis | None) -> tuple[list[Candidate], Candidate | None]: ...

    def mark_looked(self, xy: tuple[float, float], viewpoint: tuple[float, float] | None = None) -> None: ...

    def verifying(self, target: tuple[str, float, float] | None) -> None: ...

    def another_side(self, xy: tuple[float, float], viewpoint: tuple[float, float]) -> bool: ...
