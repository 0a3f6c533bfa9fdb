"""``aptk sim ...``: record runs, generate, validate and list worlds, render single views."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def register(subparsers) -> None:
    p = subparsers.add_parser("sim", help="the simulated Husky: record bags, generate/validate worlds, render views",
                              description="The simulated Husky: worlds, rendering and recording to ROS bags / MCAP.")
    sub = p.add_subparsers(dest="sim_command", metavar="SUBCOMMAND")
    p.set_defaults(func=lambda a: (p.print_help(), 0)[1])

    r = sub.add_parser("record", help="drive a world's route and write a ROS1 bag, ROS2 bag (MCAP) or MCAP file")
    _world_args(r)
    r.add_argument("--out", required=True, help="output path (a .bag file, a ROS 2 bag directory, or a .mcap file)")
    r.add_argument("--format", default=None, choices=("ros1", "ros2-mcap", "mcap"),
                   help="log format (default: from --out: .mcap -> mcap, no suffix -> ros2-mcap, else ros1)")
    r.add_argument("--route", default=None, help="'x,y;x,y;...' waypoints, 'teleop:v,w,s;...' segments, or a YAML file (default: the world's route)")
    r.add_argument("--instruction", action="append", default=None, metavar="t=S:TEXT",
                   help="an instruction published on /instruction at S seconds (repeatable; default: the world's)")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--width", type=int, default=320)
    r.add_argument("--height", type=int, default=240)
    r.add_argument("--compressed", action="store_true", help="publish JPEG on /camera/color/image_raw/compressed instead of raw rgb8")
    r.add_argument("--jpeg-quality", type=int, default=90)
    r.add_argument("--camera-hz", type=float, default=15.0)
    r.add_argument("--odom-hz", type=float, default=50.0)
    r.add_argument("--lidar-hz", type=float, default=40.0)
    r.add_argument("--speed", type=float, default=0.5, help="cruise speed along the route, m/s (at most 1.0)")
    r.add_argument("--duration", type=float, default=None, help="stop after this many simulated seconds")
    r.add_argument("--max-frames", type=int, default=None, help="stop after this many camera frames")
    r.add_argument("--no-noise", action="store_true", help="exact sensors and odometry")
    r.add_argument("--lighting", type=float, default=1.0, help="global light level (1.0 = normal)")
    r.add_argument("--compression", default="none", choices=("none", "lz4", "bz2", "zstd"),
                   help="chunk compression (ros1: lz4/bz2; mcap: lz4/zstd)")
    r.add_argument("--force", action="store_true", help="replace an existing recording at --out (once the new one is complete)")
    r.add_argument("--json", action="store_true", help="print the summary as JSON")
    r.add_argument("--quiet", action="store_true")
    r.set_defaults(func=_record)

    w = sub.add_parser("world", help="generate a random solvable world file")
    w.add_argument("--seed", type=int, required=True)
    w.add_argument("--template", default="indoor", choices=("indoor", "outdoor", "indoor-rooms", "indoor-clutter", "outdoor-far"))
    w.add_argument("--out", default=None, help="write the YAML here (default: print it)")
    w.add_argument("--force", action="store_true", help="replace an existing file at --out")
    w.set_defaults(func=_world)

    v = sub.add_parser("validate", help="check world files; errors name the file, line and field")
    v.add_argument("files", nargs="+", help="world files or bundled world names")
    v.set_defaults(func=_validate)

    ls = sub.add_parser("worlds", help="list the bundled worlds")
    ls.set_defaults(func=_worlds)

    rd = sub.add_parser("render", help="render one camera view of a world to PNG")
    _world_args(rd)
    rd.add_argument("--pose", required=True, help="robot pose x,y,yaw (map frame, metres and radians)")
    rd.add_argument("--out", required=True, help="PNG path for the colour image")
    rd.add_argument("--depth-out", default=None, help="PNG path for the depth image (16-bit millimetres)")
    rd.add_argument("--force", action="store_true", help="replace existing PNG files")
    rd.add_argument("--boxes", action="store_true", help="draw the ground-truth boxes into the colour PNG")
    rd.add_argument("--width", type=int, default=320)
    rd.add_argument("--height", type=int, default=240)
    rd.add_argument("--seed", type=int, default=0)
    rd.add_argument("--lighting", type=float, default=1.0)
    rd.add_argument("--no-noise", action="store_true")
    rd.set_defaults(func=_render)


def _world_args(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--world", default=None, help="a bundled world name (default: indoor-controlled)")
    g.add_argument("--world-file", default=None, help="a world spec file of your own")


def _load(args):
    from ..errors import WorldSpecError
    from .world import load_world

    if args.world_file:
        if not Path(args.world_file).is_file():
            raise WorldSpecError(f"--world-file {args.world_file}: no such file")
        return load_world(args.world_file)
    return load_world(args.world or "indoor-controlled")


def _record(args) -> int:
    from .record import parse_instruction, parse_route, record_run

    world = _load(args)
    fmt = args.format
    if fmt is None:
        suffix = Path(args.out).suffix
        fmt = "mcap" if suffix == ".mcap" else ("ros2-mcap" if suffix == "" else "ros1")
    route = parse_route(args.route) if args.route else None
    instr = [parse_instruction(s) for s in args.instruction] if args.instruction else None
    s = record_run(world, args.out, route=route, instructions=instr, fmt=fmt, seed=args.seed, width=args.width,
                   height=args.height, compressed=args.compressed, camera_hz=args.camera_hz, odom_hz=args.odom_hz,
                   lidar_hz=args.lidar_hz, speed=args.speed, duration_s=args.duration, max_frames=args.max_frames,
                   noise=not args.no_noise, lighting=args.lighting, jpeg_quality=args.jpeg_quality,
                   compression=args.compression, quiet=args.quiet, force=args.force)
    if args.json:
        print(json.dumps(s.to_dict(), indent=2))
    elif not args.quiet:
        print(s.render_text())
    return 0


def world_yaml(world) -> str:
    import yaml

    header = f"# {world.description}\n" if world.description else ""
    return header + yaml.safe_dump(world.to_dict(), sort_keys=False, default_flow_style=None, width=120)


def _world(args) -> int:
    from ..atomic import check_output_path, write_text_atomic
    from .generate import generate_world

    if args.out:
        check_output_path(args.out, what="--out", force=args.force)
    w = generate_world(args.seed, args.template)
    text = world_yaml(w)
    if args.out:
        write_text_atomic(args.out, text)
        print(f"wrote {args.out}: {w.name}, {len(w.objects)} objects, {len(w.obstacles)} obstacles, route of {len(w.route)} waypoints")
    else:
        sys.stdout.write(text)
    return 0


def _validate(args) -> int:
    from .world import load_world

    for f in args.files:
        w = load_world(f)
        rels = w.relations()
        n_in = sum(1 for r in rels if r[1] == "inside")
        n_on = sum(1 for r in rels if r[1] == "on")
        print(f"{f}: ok: {w.name} ({w.environment}), {len(w.objects)} objects, {len(w.obstacles)} obstacles, "
              f"{n_in} inside / {n_on} on / {len(rels) - n_in - n_on} near relations, route of {len(w.route)} waypoints, "
              f"{len(w.tasks)} tasks")
    return 0


def _worlds(args) -> int:
    from .world import bundled_worlds, load_world

    for name in bundled_worlds():
        w = load_world(name)
        print(f"{name:22s} {w.environment:8s} {len(w.objects):3d} objects  {w.description}")
    return 0


def _render(args) -> int:
    import cv2
    import numpy as np

    from ..errors import ConfigError
    from ..transforms import Transform
    from .camera import MAX_SIZE, camera_pose_from_base, default_intrinsics
    from .render import Renderer

    try:
        x, y, yaw = (float(v) for v in args.pose.split(","))
    except ValueError:
        raise ConfigError(f"--pose {args.pose!r}: expected x,y,yaw numbers") from None
    if not (16 <= args.width <= MAX_SIZE[0] and 12 <= args.height <= MAX_SIZE[1]):
        raise ConfigError(f"image size {args.width}x{args.height}: up to {MAX_SIZE[0]}x{MAX_SIZE[1]}")
    from ..atomic import check_output_path

    check_output_path(args.out, what="--out", force=args.force)
    if args.depth_out:
        if Path(args.depth_out).resolve() == Path(args.out).resolve():
            raise ConfigError(f"--depth-out {args.depth_out}: the same file as --out; give the depth image its own path")
        check_output_path(args.depth_out, what="--depth-out", force=args.force)
    world = _load(args)
    r = Renderer(world, default_intrinsics(args.width, args.height), seed=args.seed, noise=not args.no_noise)
    res = r.render(camera_pose_from_base(Transform.from_xy_yaw(x, y, yaw)), lighting=args.lighting)
    bgr = np.ascontiguousarray(res.rgb[..., ::-1])
    if args.boxes:
        for oid, (x0, y0, x1, y1) in res.boxes.items():
            cv2.rectangle(bgr, (x0, y0), (x1 - 1, y1 - 1), (0, 255, 0), 1)
            cv2.putText(bgr, oid, (x0, max(8, y0 - 2)), cv2.FONT_HERSHEY_SIMPLEX, 0.3, (0, 255, 0), 1)
    _write_png(args.out, bgr)
    if args.depth_out:
        _write_png(args.depth_out, np.clip(np.rint(res.depth * 1000), 0, 65535).astype(np.uint16))
    print(f"wrote {args.out}" + (f" and {args.depth_out}" if args.depth_out else ""))
    for o in world.objects:
        if o.id in res.visible_pixels:
            print(f"  {o.id:16s} {o.class_name:13s} box {res.boxes[o.id]} {res.visible_pixels[o.id]} px")
    return 0


def _write_png(path: str, img) -> None:
    import cv2

    from ..atomic import write_bytes_atomic
    from ..errors import ConfigError

    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise ConfigError(f"cannot encode {path} as PNG")
    write_bytes_atomic(path, buf.tobytes())
