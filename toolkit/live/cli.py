"""``aptk live robot``, ``aptk live run``, ``aptk live demo`` and ``aptk live check`` (docs/live.md)."""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from pathlib import Path

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
CONNECT_TIMEOUT_S = 10.0


def register(sub) -> None:
    p = sub.add_parser("live", help="the pipeline on a robot over Zenoh; the simulator as the robot",
                       description="Live runs over Zenoh with ROS 2 CDR payloads, laid out as zenoh-bridge-ros2dds does.")
    lsub = p.add_subparsers(dest="live_command", metavar="SUBCOMMAND")

    r = lsub.add_parser("robot", help="run the simulator as a robot process (sensors out, /cmd_vel in, the arm)")
    r.add_argument("--world", default="indoor-controlled", help="a bundled world or a world file (default indoor-controlled)")
    r.add_argument("--listen", default=DEFAULT_ENDPOINT, help=f"Zenoh endpoint to listen on (default {DEFAULT_ENDPOINT})")
    r.add_argument("--rate", type=float, default=1.0, help="simulated seconds per wall second (default 1: real time)")
    r.add_argument("--seed", type=int, default=0, help="seed of the simulator's noise")
    r.add_argument("--camera-hz", type=float, default=15.0, help="camera rate in simulated time (default 15)")
    r.add_argument("--deadman", type=float, default=0.5, help="seconds after the last /cmd_vel the base stops (default 0.5)")
    r.add_argument("--state", metavar="PATH", help="keep the robot's pose and clock here; a restart resumes from it")
    r.add_argument("--duration", type=float, default=None, help="stop after this many simulated seconds")
    r.add_argument("--fault", action="append", metavar="SENSOR:START:SECONDS", default=[],
                   help="odometry or camera publishes nothing for SECONDS, START simulated seconds after the first moving /cmd_vel (tests; repeatable)")
    r.add_argument("--namespace", default="/", help="prefix of every key, as zenoh-bridge-ros2dds --namespace")
    r.set_defaults(func=cmd_robot)

    p2 = lsub.add_parser("run", help="run the pipeline against a robot: perceive, map, ground and drive it")
    p2.add_argument("--connect", default=DEFAULT_ENDPOINT, help=f"the robot's Zenoh endpoint (default {DEFAULT_ENDPOINT})")
    p2.add_argument("--connect-timeout", type=float, default=CONNECT_TIMEOUT_S, metavar="S",
                    help=f"seconds to wait for the robot's Zenoh router before giving up, exit 2 (default {CONNECT_TIMEOUT_S:g})")
    p2.add_argument("--mode", choices=("ap", "ep"), default="ap", help="adaptive (ap) or exhaustive (ep) perception")
    p2.add_argument("--instruction", action="append", metavar="TEXT", help="an instruction to carry out (repeatable); more come on /instruction")
    p2.add_argument("--max-tasks", type=int, default=None, help="exit after this many tasks ended (default: run until SIGINT)")
    p2.add_argument("--timeout", type=float, default=None, help="exit after this many wall seconds")
    p2.add_argument("--record", metavar="RUN.mcap", help="record every message received and sent (MCAP, ROS 2 schemas)")
    p2.add_argument("--force", action="store_true", help="replace an existing --record, --json or --rerun file")
    p2.add_argument("--json", metavar="PATH", help="write the run's result (Table 1 rows, counts, latencies) as JSON")
    p2.add_argument("--rerun", metavar="OUT.rrd", help="write a Rerun recording of the run")
    p2.add_argument("--spawn", action="store_true", help="stream to a Rerun viewer instead of a file")
    p2.add_argument("--bounds", metavar="XMIN,YMIN,XMAX,YMAX", help="the map area (default: from the robot's /sim/world)")
    p2.add_argument("--particles", type=int, default=None, help="particles of the semantic map (default 10)")
    p2.add_argument("--seed", type=int, default=None, help="seed of every random choice (default 0)")
    p2.add_argument("--pose-window", type=int, default=None, metavar="N",
                    help="pose nodes each map particle keeps, older ones marginalized (default: the config's, else 120; 0 keeps all)")
    p2.add_argument("--config", metavar="PATH", help="a RunConfig as TOML or YAML; flags override it")
    p2.add_argument("--namespace", default="/", help="prefix of every key, as zenoh-bridge-ros2dds --namespace")
    p2.add_argument("--quiet", action="store_true", help="print only the summary")
    p2.set_defaults(func=cmd_run)

    d = lsub.add_parser("demo", help="robot and pipeline on loopback, the paper's two commands, Table 1")
    d.add_argument("--world", default="indoor-controlled", help="a bundled world (default indoor-controlled)")
    d.add_argument("--mode", choices=("ap", "ep", "both"), default="both")
    d.add_argument("--rate", type=float, default=2.0, help="simulated seconds per wall second (default 2)")
    d.add_argument("--camera-hz", type=float, default=15.0)
    d.add_argument("--out", default="runs/live-demo",
                   help="output folder: recordings and results (default runs/live-demo); a second run replaces its own outputs")
    d.add_argument("--force", action="store_true",
                   help="replace files in --out of the demo's output names that no aptk command wrote there")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--timeout", type=float, default=900.0, help="wall seconds allowed per mode (default 900)")
    d.set_defaults(func=cmd_demo)

    c = lsub.add_parser("check", help="step a live recording again offline and compare detections, map and decisions")
    c.add_argument("recording", help="a --record MCAP file, or a dataset ingested from one")
    c.add_argument("--quiet", action="store_true")
    c.set_defaults(func=cmd_check)
    p.set_defaults(func=lambda a: (p.print_help(), 0)[1])


@contextmanager
def stop_on_signals():
    """SIGINT and SIGTERM set the event (the loops stop, zero velocity, files closed) instead of raising."""
    stop = threading.Event()
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def handler(signum, _frame):
        stop.set()

    for s in old:
        signal.signal(s, handler)
    try:
        yield stop
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def cmd_robot(args) -> int:
    from ..errors import ConfigError
    from ..sim.world import load_world
    from .robot import RobotNode
    from .transport import ZenohTransport

    if not 0 < args.rate <= 20:
        raise ConfigError(f"--rate {args.rate}: give a factor in (0, 20]")
    if not 0 < args.camera_hz <= 60:
        raise ConfigError(f"--camera-hz {args.camera_hz}: give a rate in (0, 60]")
    if args.deadman <= 0:
        raise ConfigError("--deadman must be positive")
    faults = [parse_fault(f) for f in args.fault]
    world = load_world(Path(args.world) if Path(args.world).suffix in (".yaml", ".yml") else args.world)
    t = ZenohTransport(listen=[args.listen], namespace=args.namespace, router=True)
    try:
        robot = RobotNode(world, t, rate=args.rate, seed=args.seed, camera_hz=args.camera_hz, deadman_s=args.deadman,
                          state_path=args.state, faults=faults)
        print(f"robot: {world.name} on {args.listen} at {args.rate:g}x real time, camera {args.camera_hz:g} Hz", flush=True)
        with stop_on_signals() as stop:
            stats = robot.run(stop, duration_s=args.duration)
            interrupted = stop.is_set()
    finally:
        t.close()
    print(f"robot: {stats.camera_frames} camera frames ({stats.camera_skipped} skipped late), {stats.cmd_vel} /cmd_vel, "
          f"{stats.deadman_stops} deadman stops, {stats.arm_requests} arm requests, bad messages {stats.bad_messages or 0}", flush=True)
    return 130 if interrupted else 0


def parse_fault(text: str) -> tuple[str, float, float]:
    from ..errors import ConfigError

    parts = text.split(":")
    try:
        kind, start, dur = parts[0], float(parts[1]), float(parts[2])
    except (IndexError, ValueError):
        kind, start, dur = "", -1.0, -1.0
    if len(parts) != 3 or kind not in ("odometry", "camera") or start < 0 or dur <= 0:
        raise ConfigError(f"--fault {text!r}: expected SENSOR:START:SECONDS with SENSOR odometry or camera, e.g. odometry:5:1.5")
    return kind, start, dur


def cmd_run(args) -> int:
    from ..atomic import check_output_path, write_json_atomic
    from ..replay.cli import base_config, parse_bounds
    from .node import PipelineNode
    from .transport import ZenohTransport

    from .node import LIVE_POSE_WINDOW

    cfg = base_config(args).replace(mode=args.mode)
    # a live run is bounded unless told otherwise: the config's window, else the live default
    cfg = cfg.replace(pose_window=args.pose_window if args.pose_window is not None else (cfg.pose_window or LIVE_POSE_WINDOW))
    if not 0 < args.connect_timeout <= 3600:
        from ..errors import ConfigError

        raise ConfigError(f"--connect-timeout {args.connect_timeout:g}: give seconds in (0, 3600]")
    if args.json:
        check_output_path(args.json, what="--json", force=args.force)
    if args.record:  # before connecting: a run that cannot keep its recording should not start
        check_output_path(args.record, what="--record", force=args.force)
    logger, rr = None, None
    if args.rerun or args.spawn:
        from ..viz.rerun_log import RerunRecording

        rr = RerunRecording(args.rerun if args.rerun else None, spawn=bool(args.spawn) and not args.rerun, roots=(args.mode,),
                            force=args.force)
        logger = rr.run(args.mode)
    t = ZenohTransport(connect=[args.connect], namespace=args.namespace, wait_s=args.connect_timeout)
    try:
        node = PipelineNode(t, cfg, bounds=parse_bounds(args.bounds), record=args.record, force=args.force, logger=logger)
        with stop_on_signals() as stop:
            if not args.quiet:
                print(f"live: {args.mode.upper()} pipeline connecting to {args.connect}", flush=True)
            result = node.run(list(args.instruction or []), stop, max_tasks=args.max_tasks, timeout_s=args.timeout)
    finally:
        t.close()
        if rr is not None:
            rr.close()
    print_result(result.entry)
    if args.record:
        print(f"wrote {args.record} ({result.entry['counts']['recorded_messages']} messages)")
    if args.json:
        write_json_atomic(args.json, result.entry)
        print(f"wrote {args.json}")
    return 130 if result.interrupted else 0


def print_result(e: dict) -> None:
    c = e["counts"]
    lat = ""
    if c["latency_p50_s"] is not None:
        lat = f", frame->/cmd_vel latency p50 {c['latency_p50_s'] * 1e3:.0f} ms p99 {c['latency_p99_s'] * 1e3:.0f} ms (robot clock)"
    print(f"live {e['mode'].upper()}: {c['cycles']} cycles, {c['dropped_frames']} frames dropped (newest wins), "
          f"bad messages {c['bad_messages'] or 0}, held {c['held_s']:.1f} s{lat}")
    for i, t in enumerate(e["tasks"]):
        status = "-" if t.get("success") is None else ("ok" if t["success"] else "FAILED")
        tm = f"{t['time_s']:.1f} s" if t.get("time_s") is not None else "not finished"
        print(f"  task {i + 1} {t['text']!r}: {status}, {tm}, {t.get('cycles', 0)} cycles")


def cmd_demo(args) -> int:
    from .demo import demo

    return demo(args.world, Path(args.out), modes=["ap", "ep"] if args.mode == "both" else [args.mode], rate=args.rate,
                camera_hz=args.camera_hz, seed=args.seed, timeout_s=args.timeout, force=args.force)


def cmd_check(args) -> int:
    from .check import check, format_check

    rep = check(Path(args.recording), quiet=args.quiet)
    print(format_check(rep))
    return 0 if rep.identical else 1
