"""The one typed configuration of a run, loadable from TOML or YAML, printed into every result file."""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .yamlpos import safe_load

from .errors import ConfigError

MODES = ("ap", "ep")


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
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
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
        try:
            return RunConfig(**d)
        except TypeError as e:
            raise ConfigError(f"{where}: {e}") from None

    @staticmethod
    def load(path: str | Path) -> "RunConfig":
        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"config file not found: {path}")
        text = path.read_text()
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
