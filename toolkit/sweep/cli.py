"""``aptk sweep run | report | episode | specs`` (see docs/scale.md)."""

from __future__ import annotations

import os
import shlex
from pathlib import Path


def default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def register(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="many episodes and replays at once, locally or on a Ray cluster; resumable; HTML report",
        description="Run a grid of closed-loop episodes and replays (a sweep spec), resumably, and report on it.",
    )
    s = p.add_subparsers(dest="sweep_command", metavar="SUBCOMMAND")
    p.set_defaults(func=lambda a: (p.print_help(), 0)[1])

    r = s.add_parser(
        "run",
        help="run the spec's episodes that have no row yet",
        description="Run every episode of SPEC that has no row in --out yet; a rerun resumes.",
    )
    r.add_argument("spec", help="a sweep spec file, or a bundled spec name (aptk sweep specs)")
    r.add_argument("--out", required=True, help="the sweep folder (made if missing; reused to resume)")
    r.add_argument(
        "--workers",
        type=int,
        default=None,
        help=f"local worker processes (default: the cores, {default_workers()} here); "
        "with --ray auto, the CPUs of the local Ray instance",
    )
    r.add_argument(
        "--ray",
        metavar="auto|ADDRESS",
        default=None,
        help="run the episodes as Ray tasks: 'auto' starts a local Ray instance, else join the cluster at ADDRESS",
    )
    r.add_argument(
        "--retry-failed", action="store_true", help="rerun the episodes whose rows are errors (replacing those rows)"
    )
    r.add_argument("--quiet", action="store_true", help="no progress display")
    r.set_defaults(func=cmd_run)

    rp = s.add_parser(
        "report",
        help="one self-contained HTML page about a sweep",
        description="Success rates with Wilson intervals, paired AP/EP ratios with bootstrap intervals, task "
        "times, the slowest and failed episodes with their rerun commands, the spec.",
    )
    rp.add_argument("sweep", help="the sweep folder")
    rp.add_argument("--out", default=None, help="the HTML file (default SWEEP/report.html)")
    rp.add_argument("--force", action="store_true", help="replace an existing report file")
    rp.set_defaults(func=cmd_report)

    e = s.add_parser(
        "episode",
        help="rerun one episode of a sweep alone, here, optionally recording it for Rerun",
        description="Rerun one episode of a sweep in this process and print its Table 1 (no row is written).",
    )
    e.add_argument("sweep", help="the sweep folder")
    e.add_argument("key", help="the episode's key (a prefix is enough)")
    e.add_argument("--rerun", metavar="OUT.rrd", help="write a Rerun recording of the episode")
    e.add_argument(
        "--json", metavar="PATH", help="write the result as JSON (and Parquet beside it), as aptk run --json"
    )
    e.add_argument("--force", action="store_true", help="replace existing --json / --rerun files")
    e.set_defaults(func=cmd_episode)

    ls = s.add_parser("specs", help="list the bundled sweep specs")
    ls.set_defaults(func=cmd_specs)


def cmd_run(args) -> int:
    from .executors import LocalPool, RayPool
    from .runner import run_sweep
    from .spec import load_spec

    spec = load_spec(args.spec)
    workers = args.workers if args.workers is not None else default_workers()
    executor = RayPool(args.ray, workers) if args.ray else LocalPool(workers)
    out = Path(args.out)
    try:
        print(f"sweep {spec.name}: {len(spec.episodes)} episodes, on {executor.where}; rows in {out}/rows", flush=True)
        summary = run_sweep(spec, out, executor, retry_failed=args.retry_failed, quiet=args.quiet)
    finally:
        executor.close()
    print(
        f"ran {summary.ran} episode(s) in {summary.wall_s:.1f} s ({summary.skipped} had rows already): "
        f"{summary.ran - summary.failed} ok, {summary.failed} failed"
    )
    from . import rows

    failed = sorted(rows.failed_keys(out) & {e.key for e in spec.episodes})
    if failed:
        print(f"{len(failed)} episode(s) of this sweep failed; their logs:")
        for k in failed[:20]:
            print(f"  {out / rows.LOGS / (k + '.log')}")
        if len(failed) > 20:
            print(f"  ... and {len(failed) - 20} more in {out / rows.LOGS}")
        print(f"rerun one alone with `aptk sweep episode {shlex.quote(str(out))} KEY`, all of them with --retry-failed")
    if summary.others:
        print(f"{summary.others} row(s) in {out / rows.ROWS} are of episodes not in this spec: kept there, "
              f"left out of {summary.results.name if summary.results else 'the results'} and the report")
    print(f"wrote {summary.results}; report with `aptk sweep report {shlex.quote(str(out))}`")
    return 1 if failed else 0


def cmd_report(args) -> int:
    from ..errors import ConfigError
    from .report import write_report

    out = Path(args.out) if args.out else Path(args.sweep) / "report.html"
    if out.exists() and not args.force:
        raise ConfigError(f"{out} exists; pass --force to replace it")
    write_report(Path(args.sweep), out)
    print(f"wrote {out}")
    return 0


def cmd_episode(args) -> int:
    from ..replay.report import print_tasks
    from ..replay.compare import ap_ep_table
    from .episode import execute
    from .runner import SweepError, read_episodes

    eps = [e for e in read_episodes(Path(args.sweep)) if e.key.startswith(args.key)]
    if len(eps) != 1:
        raise SweepError(f"{args.sweep}: {'no episode' if not eps else f'{len(eps)} episodes'} with key {args.key!r}")
    ep = eps[0]
    from ..replay.cli import check_outputs

    check_outputs(args)  # before the episode runs, as aptk run does
    print(f"episode {ep.key}: {ep.label} ({ep.kind})", flush=True)
    rr = None
    if args.rerun:
        from ..viz.rerun_log import RerunRecording

        rr = RerunRecording(args.rerun, roots=[ep.mode], force=args.force)
    try:
        from .episode import TextLog

        logger = rr.run(ep.mode) if rr else TextLog()
        entry, _ = execute(ep, logger)
    finally:
        if rr:
            rr.close()
    print(ap_ep_table([entry]))
    print_tasks(entry)
    print(compare_with_row(Path(args.sweep), ep, entry))
    if args.json:
        from ..replay.results import write_results

        j, pq = write_results(args.json, [entry])
        print(f"wrote {j} and {pq}")
    if args.rerun:
        print(f"wrote {args.rerun}")
    return 0


BEHAVIOR_FIELDS = ("cycles", "detections", "behaviors_json", "first_task_success", "second_task_success")


def compare_with_row(sweep_dir: Path, ep, entry) -> str:
    """Does this rerun behave as the sweep's row says (the fields that do not depend on the machine)?"""
    from . import rows

    path = sweep_dir / rows.ROWS / f"{ep.key}.parquet"
    if not path.is_file():
        return "the sweep has no row for this episode yet"
    import pyarrow.parquet as pq

    old = pq.read_table(path).to_pylist()[0]
    if old.get("error"):
        return f"the sweep's row is an error: {old['error']}"
    new = rows.row_from_entry(ep, entry, world_hash="")
    diff = [f"{k} {old.get(k)!r} -> {new.get(k)!r}" for k in BEHAVIOR_FIELDS if old.get(k) != new.get(k)]
    return (
        ("behaves as the sweep's row (" + ", ".join(BEHAVIOR_FIELDS) + ")")
        if not diff
        else "differs from the sweep's row: " + "; ".join(diff)
    )


def cmd_specs(args) -> int:
    from .spec import BUNDLED_DIR, bundled_specs, load_spec

    for name in bundled_specs():
        s = load_spec(name)
        print(f"{name:<12} {len(s.episodes):5d} episodes  {s.description}  ({BUNDLED_DIR / (name + '.yaml')})")
    return 0
