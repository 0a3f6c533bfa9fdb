"""Sweep specs: a YAML grid of episodes (docs/scale.md), checked with the file and line of every error.

```yaml
format: aptk-sweep/1
name: table1
closed_loop:
  worlds: [indoor-controlled, outdoor-exploratory]   # bundled names or world files (relative to the spec)
  families: {indoor: 0-19, outdoor: [0, 1, 2]}       # generated worlds: template -> world seeds
replay:
  datasets: [runs/demo/dataset]                      # ingested datasets (relative to the spec)
  perception_hz: 3.0
modes: [ap, ep]
seeds: 0-2                                           # RunConfig.seed
config: {max_cycles: 600}                            # RunConfig fields for every episode
vary: {particles: [10, 20]}                          # RunConfig fields to take the grid over
```

The grid is sources x seeds x vary x modes. ``particles`` defaults to the paper's 10 indoors and 20
outdoors (as ``aptk run``), decided when the world is loaded.
"""

from __future__ import annotations

import dataclasses
import difflib
import itertools
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..config import MODES, RunConfig
from ..errors import ConfigError
from ..yamlpos import Located, bundled_or_path, load_located
from . import keys

FORMAT = "aptk-sweep/1"
BUNDLED_DIR = Path(__file__).parent / "specs"
TOP_KEYS = ("format", "name", "description", "closed_loop", "replay", "modes", "seeds", "config", "vary")
CLOSED_KEYS = ("worlds", "families")
REPLAY_KEYS = ("datasets", "perception_hz", "limit", "instructions", "bounds")
RESERVED = {"mode": "modes", "seed": "seeds"}  # RunConfig fields the grid has its own keys for


class SpecError(ConfigError):
    """A sweep spec is malformed; the message names the file, line and field."""


@dataclass(frozen=True)
class Episode:
    """One run of the grid, self-contained (the world's text travels with it, so a Ray worker on another
    machine needs nothing from this one but the datasets)."""

    key: str
    kind: str  # "closed_loop" or "replay"
    source: str  # what a person calls it: a world name, a world file, generated-indoor-3, a dataset path
    family: str  # "bundled", "file", a generator template, or "dataset"
    mode: str
    seed: int
    config: dict[str, Any]  # RunConfig fields this episode sets (mode and seed included)
    varied: dict[str, Any] = field(default_factory=dict)
    content_hash: str = ""
    world_seed: int | None = None
    world_text: str | None = None
    world_path: str | None = None
    dataset: str | None = None
    replay: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @staticmethod
    def from_dict(d: dict[str, Any]) -> "Episode":
        return Episode(**d)

    @property
    def label(self) -> str:
        extra = "".join(f" {k}={v}" for k, v in self.varied.items())
        return f"{self.source} {self.mode} seed {self.seed}{extra}"


@dataclass(frozen=True)
class SweepSpec:
    name: str
    description: str
    source: str  # the spec file
    text: str  # the spec as written
    episodes: tuple[Episode, ...]
    models: str


def _suggest(word: str, known) -> str:
    close = difflib.get_close_matches(str(word), list(known), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


class _Reader:
    def __init__(self, loc: Located, base: Path) -> None:
        self.loc = loc
        self.base = base

    def fail(self, path: tuple, msg: str) -> None:
        raise SpecError(f"{self.loc.where(path)}: {msg}")

    def mapping(self, v: Any, path: tuple, known) -> dict:
        if not isinstance(v, dict):
            self.fail(path, f"expected a mapping, got {type(v).__name__}")
        for k in v:
            if k not in known:
                self.fail(path + (k,), f"unknown field '{k}'{_suggest(k, known)}; known fields are {', '.join(known)}")
        return v

    def strings(self, v: Any, path: tuple) -> list[str]:
        if isinstance(v, str):
            v = [v]
        if not isinstance(v, list) or not all(isinstance(s, str) and s for s in v):
            self.fail(path, f"expected a list of names or paths, got {v!r}")
        return v

    def ints(self, v: Any, path: tuple) -> list[int]:
        """``3``, ``[0, 1, 5]``, ``"0-19"`` or ``"0-4,10-14"``."""
        out: list[int] = []
        if isinstance(v, bool):
            self.fail(path, f"expected integers or a range like 0-19, got {v!r}")
        if isinstance(v, int):
            return [v]
        if isinstance(v, list):
            for i, x in enumerate(v):
                if isinstance(x, bool) or not isinstance(x, int):
                    self.fail(path + (i,), f"expected an integer, got {x!r}")
            return list(v)
        if isinstance(v, str):
            for part in v.split(","):
                a, sep, b = part.strip().partition("-")
                try:
                    lo, hi = int(a), int(b) if sep else int(a)
                except ValueError:
                    self.fail(path, f"expected a range like 0-19 or 0-4,10-14, got {v!r}")
                if hi < lo:
                    self.fail(path, f"range {part.strip()!r} ends before it starts")
                out += range(lo, hi + 1)
            return out
        self.fail(path, f"expected integers or a range like 0-19, got {v!r}")
        return out

    def path_of(self, s: str) -> Path:
        p = Path(s).expanduser()
        return p if p.is_absolute() else (self.base / p)


_HINTS = typing.get_type_hints(RunConfig)


def _check_value(r: _Reader, name: str, v: Any, path: tuple) -> Any:
    """Type-check a RunConfig value against the field's annotation (ints are fine for floats)."""
    hint = _HINTS[name]
    args = (
        typing.get_args(hint)
        if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union
        else (hint,)
    )
    for t in args:
        t0 = typing.get_origin(t) or t
        if t is type(None) and v is None:
            return v
        if t0 is bool and isinstance(v, bool):
            return v
        if t0 is int and isinstance(v, int) and not isinstance(v, bool):
            return v
        if t0 is float and isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            return float(v)
        if t0 is str and isinstance(v, str):
            return v
        if t0 is dict and isinstance(v, dict):
            return v
    r.fail(path, f"{name} expects {hint}, got {v!r}")


def _config_fields(r: _Reader, d: Any, path: tuple) -> dict:
    if not isinstance(d, dict):
        r.fail(path, f"expected a mapping of RunConfig fields, got {type(d).__name__}")
    for k in d:
        if k in RESERVED:
            r.fail(path + (k,), f"set {k} with the top-level '{RESERVED[k]}:' list, not here")
    r.mapping(d, path, [f.name for f in dataclasses.fields(RunConfig) if f.name not in RESERVED])
    return d


def _world_source(r: _Reader, s: str, path: tuple) -> tuple[str, str, str, str]:
    """(label, family, text, path) of a bundled world name or a world file; an unreadable file stops the
    spec (a file that reads but does not parse becomes an error row when its episode runs)."""
    from ..sim.world import BUNDLED_DIR as WORLDS, bundled_worlds

    p = bundled_or_path(s, WORLDS)
    bundled = p.parent == WORLDS and not Path(s).suffix
    if not bundled:
        p = r.path_of(s)
    if not p.is_file():
        r.fail(path, f"no world {s!r}: not a file, and the bundled worlds are {', '.join(bundled_worlds())}")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        r.fail(path, f"cannot read world {p}: {e}")
    return (s if bundled else str(p)), ("bundled" if bundled else "file"), text, str(p)


def parse_spec_text(text: str, source: str, base: Path | None = None) -> SweepSpec:
    from ..sim.generate import TEMPLATES

    try:
        loc = load_located(text, source)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"{source}:{mark.line + 1}" if mark else source
        raise SpecError(f"{where}: not valid YAML: {getattr(e, 'problem', e)}") from None
    r = _Reader(loc, base if base is not None else Path(source).resolve().parent)
    d = loc.data
    if d is None:
        raise SpecError(f"{source}: the spec is empty")
    r.mapping(d, (), TOP_KEYS)
    if d.get("format", FORMAT) != FORMAT:
        r.fail(("format",), f"format {d['format']!r}, expected {FORMAT!r}")
    name = d.get("name", Path(source).stem)
    if not isinstance(name, str) or not name:
        r.fail(("name",), f"expected a non-empty string, got {name!r}")

    modes = d.get("modes", list(MODES))
    modes = r.strings(modes, ("modes",))
    for i, m in enumerate(modes):
        if m not in MODES:
            r.fail(("modes", i), f"unknown mode {m!r}{_suggest(m, MODES)}; modes are {', '.join(MODES)}")
    seeds = r.ints(d.get("seeds", 0), ("seeds",))

    base_cfg = _config_fields(r, d.get("config", {}) or {}, ("config",))
    base_cfg = {k: _check_value(r, k, v, ("config", k)) for k, v in base_cfg.items()}
    vary = _config_fields(r, d.get("vary", {}) or {}, ("vary",))
    axes: list[tuple[str, list]] = []
    for k, vals in vary.items():
        if not isinstance(vals, list) or not vals:
            r.fail(("vary", k), f"expected a non-empty list of values, got {vals!r}")
        axes.append((k, [_check_value(r, k, v, ("vary", k, i)) for i, v in enumerate(vals)]))
    combos = [dict(zip([a for a, _ in axes], vs)) for vs in itertools.product(*[v for _, v in axes])] or [{}]

    # each value must make a valid RunConfig: name the line of the one that does not
    def valid(cfg: dict, path: tuple) -> None:
        try:
            RunConfig.from_dict({"particles": 10, **cfg})
        except ConfigError as e:
            r.fail(path, str(e))

    for k, v in base_cfg.items():
        valid({k: v}, ("config", k))
    valid(base_cfg, ("config",))
    for k, vals in axes:
        for i, v in enumerate(vals):
            valid({**base_cfg, k: v}, ("vary", k, i))
    for combo in combos:
        valid({**base_cfg, **combo}, ("vary",))

    sources: list[dict[str, Any]] = []
    cl = d.get("closed_loop")
    if cl is not None:
        r.mapping(cl, ("closed_loop",), CLOSED_KEYS)
        for i, w in enumerate(r.strings(cl.get("worlds", []), ("closed_loop", "worlds"))):
            label, fam, wtext, wpath = _world_source(r, w, ("closed_loop", "worlds", i))
            sources.append(
                dict(
                    kind="closed_loop",
                    source=label,
                    family=fam,
                    world_text=wtext,
                    world_path=wpath,
                    content_hash=keys.file_content_hash(wtext.encode("utf-8")),
                )
            )
        fams = cl.get("families", {}) or {}
        if not isinstance(fams, dict):
            r.fail(("closed_loop", "families"), f"expected a mapping template -> world seeds, got {fams!r}")
        for t, ws in fams.items():
            if t not in TEMPLATES:
                r.fail(
                    ("closed_loop", "families", t),
                    f"unknown world family {t!r}{_suggest(t, TEMPLATES)}; families are {', '.join(TEMPLATES)}",
                )
            for s in r.ints(ws, ("closed_loop", "families", t)):
                sources.append(
                    dict(
                        kind="closed_loop",
                        source=f"generated-{t}-{s}",
                        family=t,
                        world_seed=s,
                        content_hash=keys.generated_content_hash(t, s),
                    )
                )
    rp = d.get("replay")
    replay_params: dict[str, Any] = {}
    if rp is not None:
        from ..replay.open_loop import parse_instruction

        r.mapping(rp, ("replay",), REPLAY_KEYS)
        hz = rp.get("perception_hz", 3.0)
        if isinstance(hz, bool) or not isinstance(hz, (int, float)) or hz < 0:
            r.fail(("replay", "perception_hz"), f"expected a rate >= 0 (0: every frame), got {hz!r}")
        limit = rp.get("limit")
        if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int) or limit < 1):
            r.fail(("replay", "limit"), f"expected a positive frame count, got {limit!r}")
        instr = None
        if rp.get("instructions") is not None:
            instr = []
            for i, line in enumerate(r.strings(rp["instructions"], ("replay", "instructions"))):
                try:
                    instr.append(list(parse_instruction(line)))
                except ConfigError as e:
                    r.fail(("replay", "instructions", i), str(e))
        bounds = rp.get("bounds")
        if bounds is not None and (
            not isinstance(bounds, list)
            or len(bounds) != 4
            or not all(isinstance(b, (int, float)) and not isinstance(b, bool) for b in bounds)
            or not (bounds[0] < bounds[2] and bounds[1] < bounds[3])
        ):
            r.fail(("replay", "bounds"), f"expected [xmin, ymin, xmax, ymax] with min < max, got {bounds!r}")
        replay_params = {
            "perception_hz": float(hz),
            "limit": limit,
            "instructions": instr,
            "bounds": [float(b) for b in bounds] if bounds else None,
        }
        for i, ds in enumerate(r.strings(rp.get("datasets", []), ("replay", "datasets"))):
            p = r.path_of(ds)
            sources.append(
                dict(
                    kind="replay",
                    source=str(p),
                    family="dataset",
                    dataset=str(p),
                    content_hash=keys.dataset_content_hash(p),
                )
            )
    if not sources:
        raise SpecError(
            f"{source}: the spec names no episodes: give closed_loop.worlds, closed_loop.families or replay.datasets"
        )

    models = keys.models_version()
    episodes: list[Episode] = []
    seen: set[str] = set()
    for src in sources:
        rparams = replay_params if src["kind"] == "replay" else {}
        for s in seeds:
            for combo in combos:
                for m in modes:
                    cfg = {**base_cfg, **combo, "mode": m, "seed": s}
                    key = keys.episode_key(src["kind"], src["content_hash"], cfg, rparams, models)
                    if key in seen:
                        continue  # the same world listed twice is one episode
                    seen.add(key)
                    episodes.append(
                        Episode(key=key, mode=m, seed=s, config=cfg, varied=dict(combo), replay=dict(rparams), **src)
                    )
    return SweepSpec(name, str(d.get("description", "")), source, text, tuple(episodes), models)


def bundled_specs() -> list[str]:
    return sorted(p.stem for p in BUNDLED_DIR.glob("*.yaml"))


def spec_path(name_or_path: str | Path) -> Path:
    p = bundled_or_path(name_or_path, BUNDLED_DIR)
    if not p.is_file():
        raise SpecError(
            f"no sweep spec {str(name_or_path)!r}: not a file, and the bundled specs are {', '.join(bundled_specs())}"
        )
    return p


def load_spec(name_or_path: str | Path) -> SweepSpec:
    """A bundled spec by name (toolkit/sweep/specs/NAME.yaml) or a spec file; paths in a file are relative
    to it, paths in a bundled spec to the current directory."""
    p = spec_path(name_or_path)
    bundled = p.parent == BUNDLED_DIR
    return parse_spec_text(p.read_text(encoding="utf-8"), str(p), base=Path.cwd() if bundled else p.resolve().parent)
