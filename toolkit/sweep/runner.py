"""``aptk sweep run``: the spec's episodes that have no row yet, on an executor, one row file each.

The sweep folder::

    sweep.json        name, spec file, model version, episode count, the runs made into it
    spec.yaml         the spec as last run
    episodes.json     every episode of that spec (``aptk sweep episode`` reruns one alone from it)
    rows/KEY.parquet  one per finished episode, written atomically (the truth)
    logs/KEY.log      the episode's log: its text lines, the traceback of an error
    results.parquet   the rows compacted into one file at the end of a run
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from ..atomic import write_json_atomic, write_text_atomic
from ..errors import AptkError
from . import rows
from .episode import EpisodeResult
from .executors import Executor
from .progress import SweepProgress
from .spec import Episode, SweepSpec

DIR_FORMAT = "aptk-sweep-dir/1"
META = "sweep.json"
EPISODES = "episodes.json"
SPEC_COPY = "spec.yaml"


class SweepError(AptkError):
    """A sweep folder is missing, not a sweep folder, or lacks what a command needs."""


@dataclass
class SweepSummary:
    total: int
    skipped: int
    ran: int = 0
    failed: int = 0  # of the episodes run now
    failed_keys: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    bookkeeping_s: list[float] = field(default_factory=list)  # per finished episode: row, log, progress (wall)
    bookkeeping_cpu_s: list[float] = field(default_factory=list)  # the same, this process's CPU time
    where: str = ""
    results: Path | None = None
    others: int = 0  # rows in the folder from episodes not in this spec (kept, not in results)


def read_meta(sweep_dir: Path) -> dict:
    p = Path(sweep_dir) / META
    if not p.is_file():
        raise SweepError(
            f"{sweep_dir}: not a sweep folder (no {META}); make one with `aptk sweep run SPEC --out {sweep_dir}`"
        )
    try:
        d = json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise SweepError(f"{p}: not JSON ({e.msg} at line {e.lineno})") from None
    if not isinstance(d, dict) or d.get("format") != DIR_FORMAT:
        raise SweepError(f'{p}: not an aptk sweep folder (expected "format": "{DIR_FORMAT}")')
    return d


def read_episodes(sweep_dir: Path) -> list[Episode]:
    p = Path(sweep_dir) / EPISODES
    if not p.is_file():
        raise SweepError(f"{sweep_dir}: no {EPISODES}")
    return [Episode.from_dict(d) for d in json.loads(p.read_text(encoding="utf-8"))]


def prepare(spec: SweepSpec, out: Path) -> dict:
    """Make or reuse the sweep folder; a folder with other content is refused, never written into."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SweepError(f"--out {out}: exists and is not a folder")
    meta = read_meta(out) if (out / META).exists() else None
    if meta is None and out.is_dir() and any(out.iterdir()):
        raise SweepError(f"--out {out}: a folder that is not a sweep folder and not empty; choose a new --out")
    now = datetime.now(timezone.utc).isoformat(timespec="seconds")
    meta = meta or {"format": DIR_FORMAT, "created_utc": now, "runs": []}
    meta.update(name=spec.name, spec=spec.source, models=spec.models, episodes=len(spec.episodes), updated_utc=now)
    (out / rows.ROWS).mkdir(parents=True, exist_ok=True)
    (out / rows.LOGS).mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / SPEC_COPY, spec.text)
    write_text_atomic(out / EPISODES, json.dumps([e.to_dict() for e in spec.episodes]) + "\n")
    write_json_atomic(out / META, meta)
    return meta


def run_sweep(
    spec: SweepSpec, out: Path, executor: Executor, *, retry_failed: bool = False, quiet: bool = False
) -> SweepSummary:
    out = Path(out)
    meta = prepare(spec, out)
    done = rows.done_keys(out)
    if retry_failed:
        done -= rows.failed_keys(out)
    todo = [e for e in spec.episodes if e.key not in done]
    summary = SweepSummary(total=len(spec.episodes), skipped=len(spec.episodes) - len(todo), where=executor.where)
    labels = {e.key: e.label for e in todo}
    progress = SweepProgress(len(todo), quiet=quiet)
    t0 = time.perf_counter()

    def on_result(res: EpisodeResult) -> None:
        b0, c0 = time.perf_counter(), time.process_time()
        rows.write_log(out, res.key, res.log)
        rows.write_row(out, res.row)  # last: a row on disk means its log is there too
        err = res.row.get("error")
        summary.ran += 1
        if err is not None:
            summary.failed += 1
            summary.failed_keys.append(res.key)
        progress.update(labels.get(res.key, res.key), err, float(res.row.get("wall_s") or 0.0))
        summary.bookkeeping_s.append(time.perf_counter() - b0)
        summary.bookkeeping_cpu_s.append(time.process_time() - c0)

    try:
        executor.run(todo, spec.models, on_result)
    finally:
        progress.close()
        summary.wall_s = time.perf_counter() - t0
        meta.setdefault("runs", []).append(
            {
                "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                "where": executor.where,
                "ran": summary.ran,
                "failed": summary.failed,
                "skipped": summary.skipped,
                "wall_s": round(summary.wall_s, 2),
            }
        )
        write_json_atomic(out / META, meta)
    summary.results = rows.compact(out, {e.key for e in spec.episodes})
    summary.others = len(rows.done_keys(out) - {e.key for e in spec.episodes})
    return summary
