"""The mapping configuration: particle count, resampling, sensing model, association priors."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..errors import ConfigError


@dataclass(frozen=True)
class MapConfig:
    """Parameters of the semantic-map particle filter (documented in docs/mapping.md)."""

    particles: int = 10
    resample_threshold: float = 0.5  # resample when ESS < threshold * particles
    sensing_range: float = 4.5  # metres; objects beyond are neither mapped nor expected
    bounds: tuple[float, float, float, float] = (-10.0, -10.0, 10.0, 10.0)  # xmin, ymin, xmax, ymax
    # association
    gate_probability: float = 0.997  # chi-square gate (3 dof) on the innovation
    new_object_rate: float = 0.1  # prior weight of "a new object" (times new_object_density)
    new_object_density: float = 0.1  # 1/m^3: uniform density of a new object over the visible volume
    clutter_rate: float = 0.02  # prior weight of clutter, scaled by (1 - score)
    obs_sigma_floor: float = 0.05  # metres added (in quadrature) to every observation's covariance
    obs_sigma_size_fraction: float = 0.5  # ... and this fraction of its footprint: partial views bias centroids
    duplicate_fraction: float = 0.5  # same-class observations closer than this x footprint in one frame are one
    dirichlet_prior: float = 0.02  # pseudo-count of every class in a new object's Dirichlet
    class_gate: float = 0.05  # a detection of class c may join an object only if P(c | its Dirichlet) >= this
    # negative evidence
    p_detect: float = 0.85  # probability a visible object of a mapped class is detected
    min_pixels: float = 8.0  # an object smaller than this on the image is not expected to be seen
    full_pixels: float = 20.0  # ... and expected with p_detect only from this apparent size (pixels) up
    image_margin: int = 4  # pixels: the projected centre must be this far inside the image
    occlusion_tolerance: float = 0.12  # metres the depth may fall short of the object's front
    # ... for points in a container's slot: its walls stand right in front of them, so a wall a few
    # centimetres nearer than the point already hides it (the floor behind the front wall is not seen)
    slot_occlusion_tolerance: float = 0.03
    # slot misses saturate per bearing (mapping/sectors.py): this many sectors around a container, each worth at
    # most ``sector_looks`` confident looks (log(1 - p_detect) each); 0 sectors: every frame a separate look
    view_sectors: int = 8
    sector_looks: float = 1.0
    refute_threshold: float = 0.05  # drop a hypothesis once the chance it escaped detection is below this
    # existence of seen objects: log-odds from calibrated detections (+) and visible misses (-)
    exist_threshold: float = 0.5  # a landmark is a seen object of the worlds while P(real) is at least this
    exist_floor: float = 0.1  # ... a hypothesis (to look at) between this and exist_threshold; refuted below
    # P(a detection of class c in a frame that sees a spot with no c there): false positives repeat at the
    # same spot, so a detection is worth log(p_detect / false_detection_rate) beside its score's evidence,
    # a miss log((1 - p_detect v) / (1 - false_detection_rate v)); a high rate leaves belief to the
    # calibrated score and width rather than to repetition (docs/mapping.md, "Existence of seen objects")
    false_detection_rate: float = 0.6
    exist_clamp: float = 6.0  # |log-odds| bound, so a refuted landmark can come back after a few good views
    # hypotheses from language
    hypothesis_sigma_xy: float = 0.75  # spread of a hypothesized object placed in unexplored space
    hypothesis_sigma_z: float = 0.10
    slot_sigma_xy: float = 0.12  # spread of a hypothesized object inside/on a seen object
    new_reference_weight: float = 1.0  # prior of "a new container" (times the unexplored fraction)
    # a particle's copies made by resampling draw their hypotheses over unexplored space anew (the first
    # keeps them): such a hypothesis is one draw of a place, and N copies of it put all belief on one spot.
    # Off by default: protocol v10 measured it (docs/results.md), a trade, not a gain
    redraw_unexplored: bool = False
    grid_resolution: float = 0.25  # metres; the explored-space grid over bounds
    probe_height: float = 0.2  # metres above the floor where explored-space cells are probed
    # metric layer (GTSAM iSAM2, Pose2 robot poses)
    prior_sigmas: tuple[float, float, float] = (0.01, 0.01, 0.005)  # first pose, x y (m) yaw (rad)
    # per odometry segment between two pose nodes: small base (it adds up over many short segments)
    odom_sigma_base: tuple[float, float, float] = (0.002, 0.002, 0.001)
    odom_sigma_per_m: float = 0.02  # translation noise grows with distance travelled (filtered Husky odometry)
    odom_yaw_sigma_per_rad: float = 0.02
    odom_yaw_sigma_per_m: float = 0.01  # heading drift per metre driven (skid steering: the simulator's yaw bias)
    pose_sigma_per_m: float = 0.03  # extra innovation spread from pose drift since the last pose node
    huber_k: float = 1.345  # > 0: Huber kernel (in sigmas) on detection factors; 0: plain Gaussian
    landmark_prior_sigma: float = 10.0  # weak prior that keeps a landmark's first linearization sane
    share_layers: bool = True  # copy-on-write metric layers; False gives every particle its own (benchmark baseline)
    # > 0: a layer keeps at most this many pose nodes, marginalizing the older half out when it has more
    # (bounded memory and update cost over a long live run); 0 keeps every pose (replay, closed loop)
    pose_window: int = 0
    # keyframes
    keyframe_stride: int = 5
    keyframe_capacity: int = 200

    def __post_init__(self) -> None:
        if not (0 <= self.view_sectors <= 64) or self.sector_looks <= 0:
            raise ConfigError(f"map config: view_sectors must be in 0..64 and sector_looks positive, got {self.view_sectors}, {self.sector_looks}")
        if not (1 <= self.particles <= 10000):
            raise ConfigError(f"map config: particles must be in 1..10000, got {self.particles}")
        if not (0.0 < self.resample_threshold <= 1.0):
            raise ConfigError(f"map config: resample_threshold must be in (0, 1], got {self.resample_threshold}")
        if self.sensing_range <= 0:
            raise ConfigError(f"map config: sensing_range must be positive, got {self.sensing_range}")
        b = self.bounds
        if len(b) != 4 or not (b[0] < b[2] and b[1] < b[3]):
            raise ConfigError(f"map config: bounds must be (xmin, ymin, xmax, ymax) with min < max, got {b}")
        if not (0.0 < self.p_detect < 1.0):
            raise ConfigError(f"map config: p_detect must be in (0, 1), got {self.p_detect}")
        if not (0.0 < self.gate_probability < 1.0):
            raise ConfigError(f"map config: gate_probability must be in (0, 1), got {self.gate_probability}")
        if not (0.0 < self.false_detection_rate < self.p_detect):
            raise ConfigError("map config: false_detection_rate must be in (0, p_detect)")
        if not (0.0 < self.exist_floor <= self.exist_threshold < 1.0) or self.exist_clamp <= 0:
            raise ConfigError("map config: need 0 < exist_floor <= exist_threshold < 1 and a positive exist_clamp")
        if self.pose_window != 0 and self.pose_window < 4:
            raise ConfigError(f"map config: pose_window must be 0 (unbounded) or at least 4, got {self.pose_window}")
        if self.keyframe_stride < 1 or self.keyframe_capacity < 2:
            raise ConfigError("map config: keyframe_stride must be >= 1 and keyframe_capacity >= 2")

    def replace(self, **kw) -> "MapConfig":
        return dataclasses.replace(self, **kw)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)
