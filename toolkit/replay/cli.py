"""``aptk run``, ``aptk replay``, ``aptk compare`` and ``aptk demo`` (see docs/pipeline.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

MODES = ("ap", "ep", "both")
TEMPLATES = ("indoor", "outdoor", "indoor-rooms", "indoor-clutter", "outdoor-far")  # toolkit.sim.generate.TEMPLATES


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--mode", choices=MODES, default="both", help="adaptive (ap), exhaustive (ep) perception, or both (default)")
    p.add_argument("--particles", type=int, default=None, help="particles of the semantic map (default: config, or 10 indoors / 20 outdoors)")
    p.add_argument("--seed", type=int, default=None, help="seed of every random choice (default 0)")
    p.add_argument("--config", metavar="PATH", help="a RunConfig as TOML or YAML; flags override it")
    p.add_argument("--json", metavar="PATH", help="write the results as JSON (and Parquet beside it)")
    p.add_argument("--rerun", metavar="OUT.rrd", help="write a Rerun recording with both runs side by side")
    p.add_argument("--spawn", action="store_true", help="open the Rerun viewer instead of writing a file")
    p.add_argument("--force", action="store_true", help="replace existing --json / --rerun files (once the run is complete)")
    p.add_argument("--paper", action="store_true", help="print the paper's Table 1 figures beside ours")
    p.add_argument("--quiet", action="store_true", help="no progress display")


def register(sub) -> None:
    p = sub.add_parser("run", help="closed loop in the simulator: the paper's two-command protocol, AP vs EP",
                       description="Run the paper's protocol in the simulator and print Table 1 for this run.")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--world", default=None, help="a bundled world (default indoor-controlled)")
    g.add_argument("--world-file", metavar="PATH", help="a world spec file (docs/worlds.md)")
    g.add_argument("--generate", type=int, metavar="SEED", help="a generated world of this seed")
    p.add_argument("--template", choices=TEMPLATES, default="indoor", help="template (world family) for --generate")
    p.add_argument("--max-cycles", type=int, default=None, help="perception cycles allowed per task")
    p.add_argument("--compute", default=None, metavar="PROFILE",
                   help="the clock: 'measured' (this machine's wall time, the default) or a compute profile "
                        "(husky-2019: the paper's robot computer; docs/results.md) or a profile file")
    _common(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("replay", help="open-loop replay of an ingested dataset through the pipeline",
                       description="Feed a dataset frame by frame through the pipeline with its instructions.")
    p.add_argument("dataset", help="dataset directory (aptk ingest)")
    p.add_argument("--instruction", action="append", metavar="t=SECONDS:TEXT",
                   help="instruction at a time from the first frame (repeatable); default: the dataset's own")
    p.add_argument("--realtime", action="store_true", help="pace frames by their stamps; drop (and count) the ones the pipeline cannot keep up with")
    p.add_argument("--perception-hz", type=float, default=3.0, help="perception loop rate in log time (default 3; 0 = every frame)")
    p.add_argument("--bounds", metavar="XMIN,YMIN,XMAX,YMAX", help="map area when the dataset holds no /sim/world")
    p.add_argument("--limit", type=int, default=None, help="stop after this many dataset frames")
    _common(p)
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("compare", help="two result files' Table 1 side by side, with ratios",
                       description="Print the runs of result files (aptk run/replay --json) side by side.")
    p.add_argument("results", nargs="+", help="one or two JSON result files")
    p.add_argument("--paper", choices=("controlled", "exploratory"), help="add the paper's columns for that experiment")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("demo", help="record the indoor world, ingest it, run AP and EP closed loop, write the .rrd",
                       description="The README's main command: simulate, ingest, replay and run both modes.")
    p.add_argument("--out", default="runs/demo", help="output folder (default runs/demo); a second run replaces its own outputs")
    p.add_argument("--force", action="store_true",
                   help="replace files in --out of the demo's output names that no aptk command wrote there")
    p.add_argument("--particles", type=int, default=None)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_demo)


# -- helpers --------------------------------------------------------------------------------------

def base_config(args, *, outdoor: bool = False):
    from ..config import RunConfig

    cfg = RunConfig.load(args.config) if getattr(args, "config", None) else RunConfig()
    kw = {}
    if getattr(args, "particles", None) is not None:
        kw["particles"] = args.particles
    elif not getattr(args, "config", None):
        kw["particles"] = 20 if outdoor else 10  # the paper's counts
    if getattr(args, "seed", None) is not None:
        kw["seed"] = args.seed
    if getattr(args, "max_cycles", None) is not None:
        kw["max_cycles"] = args.max_cycles
    if getattr(args, "compute", None) is not None:
        kw["compute"] = args.compute
    return cfg.replace(**kw) if kw else cfg


def modes_of(arg: str) -> list[str]:
    return ["ap", "ep"] if arg == "both" else [arg]


def load_world_arg(args):
    from ..sim.world import load_world

    if getattr(args, "generate", None) is not None:
        from ..sim.generate import generate_world

        return generate_world(args.generate, args.template)
    if getattr(args, "world_file", None):
        return load_world(Path(args.world_file))
    return load_world(args.world or "indoor-controlled")


def open_rerun(args, roots):
    if getattr(args, "rerun", None) or getattr(args, "spawn", False):
        from ..viz.rerun_log import RerunRecording

        return RerunRecording(args.rerun if args.rerun else None, spawn=bool(args.spawn) and not args.rerun, roots=roots,
                              force=args.force)
    return None


# -- commands -------------------------------------------------------------------------------------

def cmd_run(args) -> int:
    from .closed_loop import run_closed_loop
    from .compare import ap_ep_table
    from .report import print_tasks
    from .results import write_results

    check_outputs(args)
    world = load_world_arg(args)
    cfg0 = base_config(args, outdoor=world.environment == "outdoor")
    modes = modes_of(args.mode)
    rr = open_rerun(args, modes)
    entries = []
    try:
        for m in modes:
            logger = rr.run(m) if rr else None
            if logger is not None:
                logger.log_truth(world.objects)
            run = run_closed_loop(world, cfg0.replace(mode=m), logger=logger, quiet=args.quiet)
            entries.append(run.entry)
    finally:
        if rr:
            rr.close()
    print(f"world {world.name} ({world.environment}, {len(world.objects)} objects), particles {cfg0.particles}, seed {cfg0.seed}")
    from .compute import clock_label

    print(clock_label(entries[0].get("clock")))
    print(ap_ep_table(entries, paper=("exploratory" if world.environment == "outdoor" else "controlled") if args.paper else None))
    for e in entries:
        print_tasks(e)
    if args.json:
        j, pq = write_results(args.json, entries)
        print(f"wrote {j} and {pq}")
    if args.rerun:
        print(f"wrote {args.rerun}")
    return 0


def parse_bounds(s: str | None):
    if not s:
        return None
    from ..errors import ConfigError

    try:
        b = tuple(float(v) for v in s.split(","))
    except ValueError:
        b = ()
    if len(b) != 4 or not (b[0] < b[2] and b[1] < b[3]):
        raise ConfigError(f"--bounds {s!r}: expected XMIN,YMIN,XMAX,YMAX with min < max")
    from ..sim.world import check_bounds

    why = check_bounds(b)
    if why:
        raise ConfigError(f"--bounds {s!r}: {why}")
    return b


def check_outputs(args) -> None:
    """--json and --rerun are checked before the run: a place that cannot be written, or an existing file
    without --force, fails now, not after it."""
    from ..atomic import check_output_path

    if getattr(args, "json", None):
        if Path(args.json).suffix == ".parquet":
            from ..errors import ConfigError

            raise ConfigError(f"--json {args.json}: give the JSON path; the Parquet file is written beside it")
        check_output_path(args.json, what="--json", force=args.force)
        check_output_path(Path(args.json).with_suffix(".parquet"), what="--json (its Parquet file)", force=args.force)
    if getattr(args, "rerun", None):
        check_output_path(args.rerun, what="--rerun", force=args.force)


def cmd_replay(args) -> int:
    from ..dataset import Dataset
    from .compare import ap_ep_table
    from .open_loop import parse_instruction, replay
    from .results import write_results

    check_outputs(args)
    ds = Dataset.open(args.dataset)
    if len(ds) == 0:
        from ..errors import DatasetError

        raise DatasetError(f"{args.dataset}: the dataset has no frames; nothing to replay (see `aptk dataset info {args.dataset}`)")
    world = ds.world()
    instr = [parse_instruction(s) for s in args.instruction] if args.instruction else None
    cfg0 = base_config(args, outdoor=world is not None and world.environment == "outdoor")
    modes = modes_of(args.mode)
    rr = open_rerun(args, modes)
    entries = []
    try:
        for m in modes:
            logger = rr.run(m) if rr else None
            if logger is not None and world is not None:
                logger.log_truth(world.objects)
            run = replay(ds, cfg0.replace(mode=m), instructions=instr, bounds=parse_bounds(args.bounds),
                         perception_hz=args.perception_hz, realtime=args.realtime, logger=logger, quiet=args.quiet,
                         limit=args.limit, dataset_path=str(args.dataset))
            entries.append(run.entry)
    finally:
        if rr:
            rr.close()
    print(f"dataset {args.dataset}: {len(ds)} frames, {entries[0]['counts']['log_s']:.1f} s of log")
    print(ap_ep_table(entries))
    for e in entries:
        c = e["counts"]
        print(f"  {e['mode'].upper()}: {c['frames_processed']} frames processed at {c['perception_hz']:g} Hz, "
              f"{c['dropped_frames']} dropped, {c['wall_s']:.1f} s wall: {c['speedup']:.1f}x faster than the log")
    if args.json:
        j, pq = write_results(args.json, entries)
        print(f"wrote {j} and {pq}")
    if args.rerun:
        print(f"wrote {args.rerun}")
    return 0


def cmd_compare(args) -> int:
    from ..errors import ConfigError
    from .compare import compare

    if len(args.results) > 2:
        raise ConfigError("aptk compare takes one or two result files")
    print(compare(args.results, paper=args.paper))
    return 0


def cmd_demo(args) -> int:
    from .demo import demo

    return demo(Path(args.out), particles=args.particles, seed=args.seed, quiet=args.quiet, force=args.force)
