"""One episode, run the way the CLI runs it: ``run_closed_loop`` for a world (as ``aptk run``), the open-loop
``replay`` for a dataset (as ``aptk replay``). Runs in a pool process or a Ray worker; any exception
becomes an error row, so one bad world never stops a sweep."""

from __future__ import annotations

import os
import socket
import time
import traceback
from dataclasses import dataclass
from datetime import datetime, timezone
from typing import Any

from ..config import RunConfig
from ..errors import AptkError, ConfigError
from . import keys, rows
from .spec import Episode


class ModelMismatch(AptkError):
    """The worker would load other models than the sweep's key was made for."""


@dataclass
class EpisodeResult:
    key: str
    row: dict[str, Any]
    log: str


class TextLog:
    """The run logger of a sweep episode: keeps the closed loop's text lines (instructions, behaviors, task
    outcomes) for the episode's log file; the per-cycle visual logging is Rerun's job (``aptk sweep episode
    --rerun``), so it is dropped here."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def log_text(self, t_s: float, text: str, level: str = "INFO") -> None:
        self.lines.append(f"{t_s:9.2f} s {level:<5} {text}")

    def log_truth(self, objects) -> None:
        pass

    def log_step(self, t_s, frame, result, **kw) -> None:
        pass


def episode_config(ep: Episode, *, outdoor: bool) -> RunConfig:
    """The episode's RunConfig: the paper's particle count for the environment (as ``aptk run``) unless set."""
    return RunConfig.from_dict({"particles": 20 if outdoor else 10, **ep.config}, where=f"episode {ep.key}")


def load_world(ep: Episode):
    from ..sim.generate import generate_world
    from ..sim.world import parse_world_text

    if ep.world_text is not None:
        return parse_world_text(ep.world_text, ep.world_path or ep.source)
    if ep.world_seed is None:
        raise ConfigError(f"episode {ep.key}: neither a world's text nor a generated world's seed")
    return generate_world(int(ep.world_seed), ep.family)


def execute(ep: Episode, logger) -> tuple[dict[str, Any], str]:
    """Run ``ep`` with ``logger``; returns the result entry (as ``aptk run/replay --json`` writes) and the
    content hash of the world that ran ("" for a dataset without one)."""
    return _closed_loop(ep, logger) if ep.kind == "closed_loop" else _replay(ep, logger)


def _closed_loop(ep: Episode, logger) -> tuple[dict[str, Any], str]:
    from ..replay.closed_loop import run_closed_loop

    world = load_world(ep)
    logger.log_truth(world.objects)
    cfg = episode_config(ep, outdoor=world.environment == "outdoor")
    run = run_closed_loop(world, cfg, logger=logger, quiet=True)
    return run.entry, keys.file_content_hash(keys.canonical(world.raw))


def _replay(ep: Episode, logger) -> tuple[dict[str, Any], str]:
    from ..dataset import Dataset
    from ..replay.open_loop import replay

    if ep.dataset is None:
        raise ConfigError(f"episode {ep.key}: a replay without a dataset")
    ds = Dataset.open(ep.dataset)
    world = ds.world()
    cfg = episode_config(ep, outdoor=world is not None and world.environment == "outdoor")
    p = ep.replay
    instr = [(float(t), str(s)) for t, s in p["instructions"]] if p.get("instructions") else None
    run = replay(
        ds,
        cfg,
        instructions=instr,
        bounds=p.get("bounds"),
        perception_hz=p.get("perception_hz", 3.0),
        limit=p.get("limit"),
        logger=logger,
        quiet=True,
        dataset_path=str(ep.dataset),
    )
    return run.entry, keys.file_content_hash(keys.canonical(world.raw)) if world is not None else ""


def run_episode(ep: Episode, models: str) -> EpisodeResult:
    """The worker's job: the episode's row and log text, an error row when anything fails."""
    t0, c0 = time.perf_counter(), time.process_time()
    started = datetime.now(timezone.utc).isoformat(timespec="seconds")
    log = TextLog()
    try:
        here = keys.models_version()
        if here != models:
            raise ModelMismatch(
                f"host {socket.gethostname()} has models {here}, the sweep was keyed for {models}: "
                "install the same models on every worker"
            )
        entry, world_hash = execute(ep, log)
        row = rows.row_from_entry(ep, entry, world_hash=world_hash)
    except Exception as e:  # noqa: BLE001 - every failure of one episode is that episode's error row
        log.lines.append(traceback.format_exc())
        row = rows.error_row(ep, e)
    row.update(
        wall_s=time.perf_counter() - t0,
        cpu_s=time.process_time() - c0,
        host=socket.gethostname(),
        pid=os.getpid(),
        started_utc=started,
    )
    return EpisodeResult(ep.key, row, "\n".join(log.lines) + "\n")
