"""What the closed loop's clock charges for computing: this machine's wall time, or a modeled computer.

A *compute profile* (``aptk-compute-profile/1``, bundled in ``profiles/``, see docs/results.md) models
a robot's computer: a fixed cost per perception cycle (mapping, localization, behavior inference and
planning), a per-frame latency per detector architecture, which architecture each detector of the bank
is, and a cost for an instruction's language step. Re-analysis of stored keyframes costs the new
detectors' latency per keyframe.

The closed loop owns the clock (``Clock``); the pipeline never sees it. ``MeasuredClock`` charges the
wall time the work took here; ``ModeledClock`` charges the profile, so a run repeats exactly in time
as well as in behavior.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Protocol, Sequence

import yaml

from ..errors import ConfigError
from ..yamlpos import bundled_or_path

FORMAT = "aptk-compute-profile/1"
PROFILES_DIR = Path(__file__).resolve().parent / "profiles"
MEASURED = "measured"


@dataclass(frozen=True)
class ComputeProfile:
    name: str
    per_cycle_s: float
    architectures: Mapping[str, float]  # architecture -> seconds per frame
    default_architecture: str
    detectors: Mapping[str, str] = field(default_factory=dict)  # detector name -> architecture
    instruction_s: float = 0.0
    description: str = ""
    source: str = ""

    def architecture_of(self, detector: str) -> str:
        return self.detectors.get(detector, self.default_architecture)

    def detector_s(self, detector: str) -> float:
        return float(self.architectures[self.architecture_of(detector)])

    def cycle_s(self, detectors: Sequence[str]) -> float:
        """One perception cycle running ``detectors``."""
        return self.per_cycle_s + sum(self.detector_s(d) for d in detectors)

    def reanalysis_s(self, frames: int, detectors: Sequence[str]) -> float:
        """``detectors`` run over ``frames`` stored keyframes."""
        return frames * sum(self.detector_s(d) for d in detectors)

    def with_detector_latency(self, seconds: float, *, scale_general: bool = True) -> "ComputeProfile":
        """This profile with the default (tiny) architecture at ``seconds`` per frame; the others keep
        their ratio to it when ``scale_general`` (the crossover sweep)."""
        base = float(self.architectures[self.default_architecture])
        arch = {a: (s * seconds / base if scale_general else s) for a, s in self.architectures.items()}
        arch[self.default_architecture] = float(seconds)
        return dataclasses.replace(self, name=f"{self.name}@{seconds:g}s", architectures=arch)

    def to_dict(self) -> dict:
        return {"name": self.name, "per_cycle_s": self.per_cycle_s, "architectures": dict(self.architectures),
                "default_architecture": self.default_architecture, "detectors": dict(self.detectors),
                "instruction_s": self.instruction_s, "source": self.source}


def profile_names() -> list[str]:
    return sorted(p.stem for p in PROFILES_DIR.glob("*.yaml"))


def _number(d: dict, key: str, where: str, default: float | None = None) -> float:
    v = d.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or v < 0:
        raise ConfigError(f"{where}: {key} must be a non-negative number of seconds, got {v!r}")
    return float(v)


def load_profile(name_or_path: str | Path) -> ComputeProfile:
    """A bundled profile by name (``husky-2019``) or a profile file."""
    path = bundled_or_path(name_or_path, PROFILES_DIR)
    if not path.is_file():
        raise ConfigError(f"compute profile {str(name_or_path)!r} not found: give 'measured', a bundled profile "
                          f"({', '.join(profile_names())}) or a profile file")
    where = str(path)
    try:
        d = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as e:
        raise ConfigError(f"{where}: not valid YAML: {e}") from None
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise ConfigError(f"{where}: expected a mapping with format: {FORMAT}")
    known = {"format", "name", "description", "per_cycle_s", "instruction_s", "architectures", "detectors",
             "default_architecture"}
    unknown = sorted(set(d) - known)
    if unknown:
        raise ConfigError(f"{where}: unknown keys {unknown}; known keys are {sorted(known)}")
    arch = d.get("architectures")
    if not isinstance(arch, dict) or not arch:
        raise ConfigError(f"{where}: architectures must map architecture names to seconds per frame")
    archs = {str(k): _number(arch, k, f"{where}: architectures") for k in arch}
    dets = d.get("detectors") or {}
    if not isinstance(dets, dict):
        raise ConfigError(f"{where}: detectors must map detector names to architectures")
    default = str(d.get("default_architecture", ""))
    for name, a in list(dets.items()) + [("default_architecture", default)]:
        if a not in archs:
            raise ConfigError(f"{where}: {name}: architecture {a!r} is not one of {sorted(archs)}")
    return ComputeProfile(name=str(d.get("name") or path.stem), per_cycle_s=_number(d, "per_cycle_s", where),
                          architectures=archs, default_architecture=default,
                          detectors={str(k): str(v) for k, v in dets.items()},
                          instruction_s=_number(d, "instruction_s", where, 0.0),
                          description=str(d.get("description", "")), source=where)


def check_compute(value: str) -> None:
    """Raise ConfigError unless ``value`` is 'measured' or a loadable profile (RunConfig validation)."""
    if value != MEASURED:
        load_profile(value)


class Clock(Protocol):
    """What the closed loop charges its simulated clock for computing."""

    @property
    def name(self) -> str: ...

    @property
    def deterministic(self) -> bool: ...

    def cycle_s(self, detectors: Sequence[str], wall_s: float) -> float: ...

    def instruction_s(self, wall_s: float) -> float: ...

    def reanalysis_s(self, frames: int, detectors: Sequence[str], wall_s: float) -> float: ...

    def describe(self) -> dict: ...


@dataclass(frozen=True)
class MeasuredClock:
    """The wall time this machine took (honest, and it varies run to run with the machine's load)."""

    name: str = MEASURED
    deterministic: bool = False

    def cycle_s(self, detectors: Sequence[str], wall_s: float) -> float:
        return wall_s

    def instruction_s(self, wall_s: float) -> float:
        return wall_s

    def reanalysis_s(self, frames: int, detectors: Sequence[str], wall_s: float) -> float:
        return wall_s

    def describe(self) -> dict:
        return {"kind": "measured", "name": MEASURED}


@dataclass(frozen=True)
class ModeledClock:
    """The profile's cost of the work, whatever this machine took."""

    profile: ComputeProfile
    deterministic: bool = True

    @property
    def name(self) -> str:
        return self.profile.name

    def cycle_s(self, detectors: Sequence[str], wall_s: float) -> float:
        return self.profile.cycle_s(detectors)

    def instruction_s(self, wall_s: float) -> float:
        return self.profile.instruction_s

    def reanalysis_s(self, frames: int, detectors: Sequence[str], wall_s: float) -> float:
        return self.profile.reanalysis_s(frames, detectors)

    def describe(self) -> dict:
        return {"kind": "modeled", "name": self.profile.name, "profile": self.profile.to_dict()}


def clock_for(compute: str) -> Clock:
    """The clock ``RunConfig.compute`` names."""
    return MeasuredClock() if compute == MEASURED else ModeledClock(load_profile(compute))


def clock_label(entry_clock: dict | None) -> str:
    """One line for a result's clock (Table 1 headings)."""
    if not entry_clock or entry_clock.get("kind") == "measured":
        return "clock: measured (this machine's wall time)"
    p = entry_clock.get("profile", {})
    return (f"clock: {entry_clock.get('name')} compute profile (modeled: {p.get('per_cycle_s', 0):.3f} s per cycle "
            f"+ per detector {', '.join(f'{a} {s:.4g} s' for a, s in p.get('architectures', {}).items())})")
