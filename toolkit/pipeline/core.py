"""The pipeline core: one object that replay, the closed-loop simulator and the live robot drive alike.

``instruct(text, stamp_ns)``: parse and ground the instruction (three models), choose the detector set
(AP: the cheapest cover of the perception model's classes; EP: the whole bank), re-analyze stored
keyframes when AP now needs classes it never ran, and put the annotations into the map.

``step(frame) -> StepResult``: odometry into the map, detection with the active detectors, 2D -> 3D
lifting, mapping, localization (the top world's pose) and the occupancy grid from the scan, behavior
inference in every particle's world, and the policy (a reachable goal next to the chosen target).
Every stage is timed (``toolkit.timing``); the step's own wall time is the ``cycle`` timing, the
perception loop period of Table 1.

No stage knows which source feeds it. The stages are typed by the Protocols of
``toolkit.pipeline.stages`` and passed in (or loaded with their defaults), so tests, the oracle
ablation and ``aptk map eval`` (with ``NullPolicy``) hand in their own.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Sequence, TypeVar

import numpy as np

from ..config import RunConfig
from ..errors import AptkError
from ..messages import Behavior, Frame, Observation3D, StepResult, WorldHypothesis, WorldObject
from ..planning.goals import ViewGeometry
from ..planning.grid import OccupancyGrid
from ..planning.scanmatch import ScanMatcher
from ..planning.depth import depth_points
from ..planning.policy import Candidate, Commitment
from ..timing import StageTimer
from ..transforms import Transform
from .policies import LOOKED_RADIUS_M, GoalPolicy
from .stages import DetectorBank, Grounder, Grounding, Lifter, Policy, WorldModel

T = TypeVar("T")


class PipelineError(AptkError):
    """The pipeline was driven wrongly (a step before any instruction) or a stage is missing."""


@dataclass(frozen=True)
class InstructResult:
    """What ``instruct`` did: the grounding, the detector set, and any re-analysis of past frames."""

    stamp_ns: int
    text: str
    grounding: Grounding
    detectors: tuple[str, ...]
    mapped_classes: frozenset[str]
    uncovered: frozenset[str]
    reanalyzed_classes: frozenset[str]
    reanalysis_s: float
    timings_s: dict[str, float] = field(default_factory=dict)
    reanalysis_frames: int = 0  # stored keyframes the new detectors ran over
    reanalysis_detectors: tuple[str, ...] = ()


# scan-matched odometry is good to a few centimetres where wheel odometry drifts ~2 % of the distance: the
# map's pose graphs weigh it accordingly, so detections of landmarks do not pull the poses off it. Not in an
# open yard (RunConfig.scan_matching "open"): matched on a few far returns the heading holds, but the pose
# is good to tenths of a metre, and graphs that trusted it to centimetres kept a ball seen frame after frame
# from adding up to a landmark (outdoor 3 AP, matched on the near returns first: 247 cycles, 133 without the trust)
SCAN_MATCHED_ODOMETRY: dict[str, Any] = {"odom_sigma_per_m": 0.003, "odom_yaw_sigma_per_rad": 0.003, "odom_yaw_sigma_per_m": 0.002,
                                         "pose_sigma_per_m": 0.01}


def grid_resolution_for(bounds: Sequence[float], max_cells: int = 40_000) -> float:
    """0.1 m cells, coarser for big areas so A* stays fast (at most ``max_cells`` cells)."""
    area = (bounds[2] - bounds[0]) * (bounds[3] - bounds[1])
    return max(0.1, round(math.sqrt(area / max_cells) + 0.005, 2))


class Pipeline:
    """See the module docstring. ``world_bounds`` = (xmin, ymin, xmax, ymax) of the map frame.

    Stages left out are loaded with their defaults: the trained language models and detector bank,
    the depth lifter, a ``SemanticMap`` configured from ``config`` and the ``GoalPolicy``."""

    def __init__(self, config: RunConfig, world_bounds: Sequence[float], *, grounder: Grounder[Any] | None = None,
                 bank: DetectorBank | None = None, lifter: Lifter | None = None, semantic_map: WorldModel | None = None,
                 policy: Policy | None = None, sensing_range: float | None = None, view: ViewGeometry | None = None,
                 grid: OccupancyGrid | None = None, localize_with_map: bool = True, warm_up: bool = True) -> None:
        self.config = config
        b = tuple(float(v) for v in world_bounds)
        if len(b) != 4:
            raise PipelineError(f"world_bounds must be (xmin, ymin, xmax, ymax), got {tuple(world_bounds)}")
        self.bounds: tuple[float, float, float, float] = (b[0], b[1], b[2], b[3])
        self.sensing_range = float(config.sensing_range_m or sensing_range or 4.5)
        self.timer = StageTimer()
        if grounder is None:
            from ..nlu.grounder import Grounder as TrainedGrounder

            grounder = TrainedGrounder.load()
        if bank is None:
            from ..perception.bank import DetectorBank as TrainedBank

            bank = TrainedBank.load()
        if lifter is None:
            from ..perception.lift import Lifter as DepthLifter

            lifter = DepthLifter(max_range=self.sensing_range, size_evidence=bank.size_evidence, verify=bank.checked)
        if semantic_map is None:
            from ..mapping.config import MapConfig
            from ..mapping.semantic_map import SemanticMap

            mc = MapConfig(particles=config.particles, resample_threshold=config.resample_threshold,
                           sensing_range=self.sensing_range, bounds=self.bounds,
                           keyframe_stride=config.keyframe_stride, keyframe_capacity=config.keyframe_capacity,
                           pose_window=config.pose_window, redraw_unexplored=config.redraws_unexplored,
                           **(SCAN_MATCHED_ODOMETRY if config.trusts_scan_matching else {}))
            from ..mapping.streams import DecisionStreams

            # one stream per random decision (common random numbers): AP and EP differ only where maps do
            semantic_map = SemanticMap(mc, np.random.default_rng(config.seed), streams=DecisionStreams(config.seed))
        self.grounder: Grounder[Any] = grounder
        self.bank: DetectorBank = bank
        self.lifter: Lifter = lifter
        self.map: WorldModel = semantic_map
        self.view = view or ViewGeometry()
        self.localize_with_map = localize_with_map
        self.robot_pose: Transform | None = None
        self.grid = grid or OccupancyGrid(self.bounds, grid_resolution_for(self.bounds))
        self.scan_matcher = ScanMatcher(open_yard=config.scan_matching == "open") if config.scan_matches else None
        self.bumps: list[tuple[float, float]] = []  # shared with the executive (places it bumped into something)
        if policy is None:
            commitment = Commitment() if config.commitment else None
            policy = GoalPolicy(self.grid, self.view, self.bumps, commitment=commitment)
        self.policy: Policy = policy
        self.grounding: Grounding | None = None
        self.instructions: list[InstructResult] = []
        self.detectors: tuple[str, ...] = ()
        self.mapped_classes: frozenset[str] = frozenset()
        self.ran_classes: frozenset[str] = frozenset()  # classes some detector has looked for so far
        self.reanalysis_s = 0.0
        self.hypotheses: list[WorldHypothesis] = []
        self.candidates: list[Candidate] = []
        self.best: Candidate | None = None  # the policy's choice at the last step (its target object)
        self.steps = 0
        self._overlap_pool: ThreadPoolExecutor | None = None
        if warm_up:
            self._warm_up()

    @property
    def mode(self) -> str:
        return self.config.mode

    # -- instructions --------------------------------------------------------------------------------
    def instruct(self, text: str | None, stamp_ns: int, *, tree: str | None = None) -> InstructResult:
        from ..perception.select import select_detectors

        t: dict[str, float] = {}
        with self.timer.stage("language"):
            t0 = time.perf_counter()
            grounding = self.grounder.ground(text, tree) if tree is not None else self.grounder.ground(text)
            t["language"] = time.perf_counter() - t0
        needed = frozenset(grounding.detectors)
        if self.mode == "ep":
            detectors = tuple(self.bank.names)
            mapped = frozenset(c for d in self.bank.detectors for c in d.classes)
            uncovered = needed - mapped
        else:
            sel = select_detectors(self.bank, needed)
            detectors, mapped, uncovered = sel.detectors, frozenset(sel.covered), frozenset(sel.uncovered)
        new = mapped - self.ran_classes
        spent, reanalyzed = 0.0, frozenset[str]()
        re_frames, sub = 0, tuple[str, ...]()
        if new and self.steps > 0 and len(self.map.keyframes) > 0:
            # Detectors for these classes never ran: look for them in the stored past frames (AP only;
            # EP ran everything from the start, so it has nothing new).
            sub = select_detectors(self.bank, new).detectors

            def detect_and_lift(frame: Frame, names: tuple[str, ...] = sub,
                                classes: frozenset[str] = new) -> list[Observation3D]:
                dets = [d for d in self.bank.detect(frame.rgb, names) if d.class_name in classes]
                return self.lifter.lift(frame, dets) if dets else []

            with self.timer.stage("reanalysis"):
                re_frames = len(self.map.keyframes)  # none has seen the new classes: they never ran
                self.map.set_detection(self.bank.detection_probability(sub))
                spent = float(self.map.reanalyze(detect_and_lift, set(new)))
            t["reanalysis"] = spent
            self.reanalysis_s += spent
            reanalyzed = new
        self.map.set_detection(self.bank.detection_probability(detectors))  # how reliably they find each class
        with self.timer.stage("annotate"):
            t0 = time.perf_counter()
            self.map.annotate(list(grounding.annotations))
            t["annotate"] = time.perf_counter() - t0
        self.ran_classes = self.ran_classes | mapped
        self.grounding, self.detectors, self.mapped_classes = grounding, detectors, mapped
        res = InstructResult(int(stamp_ns), grounding.text or (text or ""), grounding, detectors, mapped, uncovered,
                             reanalyzed, spent, t, re_frames, tuple(sub) if reanalyzed else ())
        self.instructions.append(res)
        return res

    # -- frames --------------------------------------------------------------------------------------
    def step(self, frame: Frame, *, odom_pose: Transform | None = None) -> StepResult:
        """One perception cycle on ``frame``. ``odom_pose`` is the wheel odometry (odom <- base_link) when
        the source has it apart from the frame's map-frame belief; otherwise ``frame.base_pose`` serves."""
        grounding = self.grounding
        if grounding is None:
            raise PipelineError("Pipeline.step called before any instruction; call instruct(text, stamp_ns) first")
        tm = self.timer
        t: dict[str, float] = {}
        c0 = time.perf_counter()

        def run(name: str, fn: Callable[[], T]) -> T:
            t0 = time.perf_counter()
            with tm.stage(name):
                out = fn()
            t[name] = time.perf_counter() - t0
            return out

        odom = odom_pose if odom_pose is not None else frame.base_pose
        # the detectors read only the image: they run while the lidar corrects the pose
        pending = self._overlap().submit(self.bank.detect, frame.rgb, self.detectors) \
            if self.detectors and self.scan_matcher is not None and frame.scan is not None else None
        if self.scan_matcher is not None:
            frame, odom = run("scan_match", lambda: self._scan_matched(frame, odom))
        run("predict", lambda: self.map.predict(odom, frame.stamp_ns))
        if pending is not None:
            detections = run("detect", lambda: list(pending.result()))
        else:
            detections = run("detect", lambda: list(self.bank.detect(frame.rgb, self.detectors)) if self.detectors else [])
        observations = run("lift", lambda: list(self.lifter.lift(frame, detections)) if detections else [])
        run("map", lambda: self.map.observe(frame, observations, set(self.mapped_classes)))
        hyps = run("hypotheses", lambda: list(self.map.hypotheses()))
        top = max(hyps, key=lambda h: h.weight) if hyps else None
        robot = self._localize(frame, top)
        scan = frame.scan
        if scan is not None:
            # with scan matching the lidar map is built on the matched pose, the pose it is matched against
            at = frame.base_pose if self.scan_matcher is not None else robot
            run("occupancy", lambda: self.grid.update_scan(scan, at))
            # walls and cabinets the lidar found: the map hypothesizes unseen objects clear of them
            self.map.note_structure(self.grid.walls(), self.grid.bounds, self.grid.resolution)
        if self.config.depth_obstacles and frame.depth_source is not None:  # the camera's layer, whatever detectors run
            camera = robot @ frame.base_pose.inverse() @ frame.camera_pose
            pts = run("obstacles", lambda: depth_points(frame.depth, frame.intrinsics, camera))
            self.grid.update_depth(pts.obstacles, pts.floor)
        if self.policy.infers_behaviors:
            per_world = run("behavior", lambda: self._behaviors(grounding, hyps))
        else:
            per_world = []
        cands, best = run("policy", lambda: self.policy.choose(per_world, robot, top))
        t["cycle"] = time.perf_counter() - c0
        self.hypotheses, self.candidates, self.best = hyps, cands, best
        self.steps += 1
        self.robot_pose = robot
        behavior: Behavior | None = best.behavior if best is not None else None
        return StepResult(int(frame.stamp_ns), self.mode, tuple(self.detectors), tuple(detections), tuple(observations),
                          behavior, float(top.weight) if top else 0.0, t, frame.index,
                          robot_pose=robot, observed_from=frame.base_pose, hypotheses=tuple(hyps), worlds=len(hyps), candidates=tuple(cands[:5]),
                          score=best.score if best else 0.0,
                          detected_objects=sum(1 for o in top.objects if not o.is_predicted) if top else 0,
                          predicted_objects=sum(1 for o in top.objects if o.is_predicted) if top else 0,
                          effective_sample_size=float(self.map.effective_sample_size()),
                          grounding_text=grounding.text)

    def _scan_matched(self, frame: Frame, odom: Transform) -> tuple[Frame, Transform]:
        """``frame`` and its odometry with the scan matcher's correction of the believed pose applied (the
        correction first updated by this frame's scan against the grid so far)."""
        matcher = self.scan_matcher
        assert matcher is not None
        if frame.scan is not None:
            matcher.update(self.grid, frame.scan, frame.base_pose)
        c = matcher.correction
        start = frame.base_pose @ odom.inverse()  # map <- odom
        in_odom = start.inverse() @ c @ start  # the same correction on the odometry's side
        fixed = replace(frame, base_pose=c @ frame.base_pose, camera_pose=c @ frame.camera_pose,
                        odom_pose=None if frame.odom_pose is None else in_odom @ frame.odom_pose)
        return fixed, in_odom @ odom

    def _behaviors(self, grounding: Grounding, hyps: list[WorldHypothesis]) -> list[tuple[WorldHypothesis, list[Behavior]]]:
        """Each world's behaviors. Worlds equal in all that grounding reads (objects, relations, robot
        pose: particles that share a metric layer and their hypotheses, about half of them) are
        inferred once; the result is the same as inferring each. Across cycles the grounding keeps
        the behaviors of the worlds it answered (``nlu.grounder``, by what the model reads of a world),
        so a world that only moved a little is not inferred again."""
        memo: dict[tuple, list[Behavior]] = {}
        out = []
        for h in hyps:
            key = (h.objects, h.relations, h.robot_pose)
            got = memo.get(key)
            if got is None:
                got = memo[key] = list(self.grounder.behaviors(grounding, h))
            out.append((h, list(got)))
        return out

    def _warm_up(self) -> None:
        """Start-up work a robot does before the first command, so no run pays it inside a timed cycle
        (and AP and EP compare fairly): open every detector's ONNX session and run it once (the first
        inference allocates), build the parser's tables."""
        names = tuple(self.bank.names)
        if names:
            self.bank.detect(np.zeros((self.config.image_height, self.config.image_width, 3), np.uint8), names)
        try:
            self.grounder.ground("go to the box")
        except AptkError:
            pass

    def _localize(self, frame: Frame, top: WorldHypothesis | None) -> Transform:
        """map <- base_link the rest of the cycle works in: the top world's pose estimate (its objects live
        in that frame, corrected for odometry drift), or the frame's with ``localize_with_map`` off."""
        if self.localize_with_map and top is not None:
            return top.robot_pose
        return frame.base_pose

    def took(self, target: WorldObject) -> None:
        """The arm took ``target`` (a successful grasp): the map refutes what it held on that spot
        (``SemanticMap.take``), so a later task is not sent back to an object the robot carries, nor to
        a false landmark the detectors made of it."""
        self.map.take(target.position[:2], target.class_name)

    def mark_looked(self, xy: tuple[float, float], viewpoint: tuple[float, float] | None = None) -> None:
        """The executive looked at a target's place for a while without the map confirming (or refuting)
        it, or could not get to its goal: the policy discounts behaviors targeting that place from now on
        and avoids ``viewpoint`` for goals there (a safety net beside the map's own negative evidence, for
        places the camera cannot see into from where it stood, and for false detections); the map gives
        the place up (``SemanticMap.give_up``): its hypotheses and uncertain landmarks there are refuted
        and re-sampled elsewhere."""
        self.policy.mark_looked(xy, viewpoint)
        self.map.give_up(xy, LOOKED_RADIUS_M)

    def verifying(self, target: tuple[str, float, float] | None) -> None:
        """The executive is verifying the seen target of this class at this place (a second look before
        the arm goes; None: nothing is being verified): the policy holds that target meanwhile."""
        self.policy.verifying(target)

    def look_from_another_side(self, xy: tuple[float, float], viewpoint: tuple[float, float]) -> bool:
        """The executive looked at a hypothesized target's place from ``viewpoint`` without the map
        confirming it. The first time for a place the policy only avoids that viewpoint there (the walls
        of a box hide its floor from some sides: the next goal for the place is another stand-off) and
        True is returned; after that False, and the caller gives the place up (``mark_looked``)."""
        return self.policy.another_side(xy, viewpoint)

    def top_world(self) -> WorldHypothesis | None:
        return max(self.hypotheses, key=lambda h: h.weight) if self.hypotheses else None

    def _overlap(self) -> ThreadPoolExecutor:
        if self._overlap_pool is None:
            self._overlap_pool = ThreadPoolExecutor(1, thread_name_prefix="aptk-step")
        return self._overlap_pool

    def close(self) -> None:
        if self._overlap_pool is not None:
            self._overlap_pool.shutdown(wait=True)
            self._overlap_pool = None
        self.bank.close()
