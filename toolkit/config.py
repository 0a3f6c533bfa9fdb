"""The one typed configuration of a run, loadable from TOML or YAML, printed into every result file."""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .yamlpos import safe_load

from .errors import ConfigError

MODES = ("ap", "ep")
SCAN_MATCHING = ("auto", "on", "off", "open")
REDRAW_UNEXPLORED = ("auto", "on", "off")


@dataclass(frozen=True)
class RunConfig:
    mode: str = "ap"  # "ap" adaptive perception, "ep" exhaustive perception
    particles: int = 10
    sensing_range_m: float | None = None  # None: the world's (4.5 m indoors, 7 m outdoors)
    speed_limit_m_per_cycle: float = 0.3
    seed: int = 0
    resample_threshold: float = 0.5  # resample when ESS < threshold * N
    keyframe_stride: int = 5  # keep every n-th frame for re-analysis
    keyframe_capacity: int = 200
    image_width: int = 320
    image_height: int = 240
    max_cycles: int = 600
    compute: str = "measured"  # the closed loop's clock: "measured" (wall time here) or a compute profile (husky-2019)
    commitment: bool = True  # the policy keeps its target while it makes headway (toolkit/planning/policy.py)
    depth_obstacles: bool = True  # the camera's depth image marks obstacles in the planning grid (planning/depth.py)
    # the lidar corrects the odometry's drift before the map (planning/scanmatch.py): "on", "off", "open" or
    # "auto". "on": matched, and the map's pose graphs trust the matched odometry (to centimetres on walls);
    # "open": matched (in an open yard on the far returns of rocks and furniture), the map keeping its
    # wheel-odometry noise (a sparse match is good to tenths of a metre); "auto": ``for_environment``
    # resolves it for a world (on indoors, open outdoors), a caller that knows none (replay, live) takes "on"
    scan_matching: str = "auto"
    # > 0: each map particle's pose graph keeps at most this many pose nodes, older ones marginalized out
    # (mapping/metric.py; bounded memory over a long live run); 0 keeps all (replay and the closed loop)
    pose_window: int = 0
    # resampling's copies of a particle draw its hypotheses over unexplored space anew (MapConfig
    # redraw_unexplored, docs/mapping.md): "off" (default), "on", or "auto" (``for_environment``: on
    # outdoors, off indoors; a caller that knows no environment, replay or live, takes off). Off: neither
    # on nor auto finished more protocol episodes (docs/results.md, v10 and session 15's held-out worlds).
    # true / false in a file mean on / off
    redraw_unexplored: str = "off"

    def __post_init__(self) -> None:
        _check_types(self)
        if self.scan_matching not in SCAN_MATCHING:
            raise ConfigError(f"config: scan_matching must be one of {SCAN_MATCHING}, got {self.scan_matching!r}")
        if self.redraw_unexplored not in REDRAW_UNEXPLORED:
            raise ConfigError(f"config: redraw_unexplored must be one of {REDRAW_UNEXPLORED}, got {self.redraw_unexplored!r}")
        if self.mode not in MODES:
            raise ConfigError(f"config: mode must be one of {MODES}, got {self.mode!r}")
        if not (1 <= self.particles <= 10000):
            raise ConfigError(f"config: particles must be in 1..10000, got {self.particles}")
        if self.speed_limit_m_per_cycle <= 0:
            raise ConfigError("config: speed_limit_m_per_cycle must be positive")
        if not (0.0 < self.resample_threshold <= 1.0):
            raise ConfigError("config: resample_threshold must be in (0, 1]")
        if self.sensing_range_m is not None and self.sensing_range_m <= 0:
            raise ConfigError("config: sensing_range_m must be positive")
        from .replay.compute import check_compute

        check_compute(self.compute)

        for name, lo, hi in _INT_RANGES:
            v = getattr(self, name)
            if not lo <= v <= hi:
                raise ConfigError(f"config: {name} must be in {lo}..{hi}, got {v}")
        if 0 < self.pose_window < 4:
            raise ConfigError(f"config: pose_window must be 0 (keep every pose) or at least 4, got {self.pose_window}")

    @property
    def scan_matches(self) -> bool:
        """Whether the pipeline matches scans ("auto" not resolved for a world counts as on)."""
        return self.scan_matching != "off"

    @property
    def trusts_scan_matching(self) -> bool:
        """Whether the map's pose graphs weigh the matched odometry as good to centimetres ("on", and "auto"
        not resolved for a world); "open" matches but keeps the wheel odometry's noise."""
        return self.scan_matching in ("on", "auto")

    @property
    def redraws_unexplored(self) -> bool:
        """Whether resampling redraws the unexplored-space hypotheses ("auto" not resolved counts as off)."""
        return self.redraw_unexplored == "on"

    def for_environment(self, environment: str) -> "RunConfig":
        """This config with "auto" resolved for a world's environment. Scan matching: "on" indoors, "open"
        outdoors (the matcher takes the far returns there, ``planning.scanmatch.match_returns``, and the map
        does not trust the sparse match to centimetres; before session 11 it was off outdoors). The redraw
        at resampling: "on" outdoors, "off" indoors (docs/mapping.md; docs/results.md, v10 and the held-out
        worlds)."""
        outdoor = environment == "outdoor"
        cfg = self
        if cfg.scan_matching == "auto":
            cfg = cfg.replace(scan_matching="open" if outdoor else "on")
        if cfg.redraw_unexplored == "auto":
            cfg = cfg.replace(redraw_unexplored="on" if outdoor else "off")
        return cfg

    def replace(self, **kw) -> "RunConfig":
        return dataclasses.replace(self, **kw)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @staticmethod
    def from_dict(d: dict[str, Any], *, where: str = "config") -> "RunConfig":
        names = {f.name for f in dataclasses.fields(RunConfig)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ConfigError(f"{where}: unknown keys {unknown}; known keys are {sorted(names)}")
        if isinstance(d.get("redraw_unexplored"), bool):  # the option's first form: a switch
            d = {**d, "redraw_unexplored": "on" if d["redraw_unexplored"] else "off"}
        try:
            return RunConfig(**d)
        except TypeError as e:
            raise ConfigError(f"{where}: {e}") from None

    @staticmethod
    def load(path: str | Path) -> "RunConfig":
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"config file not found: {path}")
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError as e:
            raise ConfigError(f"{path}: not a UTF-8 text file ({e.reason} at byte {e.start})") from None
        try:
            if path.suffix == ".toml":
                d = tomllib.loads(text)
            else:
                d = safe_load(text) or {}
        except (tomllib.TOMLDecodeError, yaml.YAMLError) as e:
            raise ConfigError(f"{path}: cannot parse: {e}") from None
        if not isinstance(d, dict):
            raise ConfigError(f"{path}: expected a mapping at the top level")
        return RunConfig.from_dict(d, where=str(path))


_INT_RANGES = (("seed", 0, 2**63 - 1), ("keyframe_stride", 1, 10_000), ("keyframe_capacity", 1, 100_000),
               ("pose_window", 0, 1_000_000), ("image_width", 16, 4096), ("image_height", 12, 4096), ("max_cycles", 1, 10_000_000))
_KINDS = {"int": (int,), "float": (int, float), "str": (str,), "bool": (bool,), "float | None": (int, float, type(None))}


def _check_types(cfg: RunConfig) -> None:
    """Each field of the type it is declared with (a TOML/YAML value of another type is named at load
    time, not found at the first cycle); floats must be finite."""
    import math

    for f in dataclasses.fields(cfg):
        kinds = _KINDS.get(str(f.type))
        if kinds is None:
            continue
        v = getattr(cfg, f.name)
        bad = not isinstance(v, kinds) or (isinstance(v, bool) and bool not in kinds)
        if not bad and isinstance(v, float) and not math.isfinite(v):
            raise ConfigError(f"config: {f.name} must be a finite number, got {v}")
        if bad:
            raise ConfigError(f"config: {f.name} must be {f.type.replace('|', 'or')}, got {type(v).__name__} {v!r}")
