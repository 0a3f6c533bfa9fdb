"""``aptk ingest LOG [LOG...] --out DIR``: logs of one run into a dataset."""

from __future__ import annotations

import argparse
import sys


def register(sub) -> None:
    p = sub.add_parser(
        "ingest",
        help="turn ROS1/ROS 2 bags or MCAP files of one run into a dataset (Parquet + meta)",
        description="Ingest the logs of one run (split bags are merged in time order) into a dataset directory.",
    )
    p.add_argument("logs", nargs="+", help="ROS1 .bag files, ROS 2 bag folders (metadata.yaml) or .mcap files")
    p.add_argument("--out", "-o", required=True, help="dataset directory to create")
    p.add_argument("--profile", default="husky", help="topic profile: a bundled name (husky) or a YAML file")
    p.add_argument("--topic", action="append", default=[], metavar="ROLE=TOPIC",
                   help="map a role to a topic (repeatable); ROLE= leaves the role out")
    p.add_argument("--image-codec", choices=("png", "jpeg", "raw"), default="png",
                   help="how raw Images are stored (CompressedImage always passes through); depth is PNG unless raw")
    p.add_argument("--mcap", action="store_true", help="also write dataset.mcap (synchronized stream, ROS 2 schemas)")
    p.add_argument("--salvage", action="store_true", help="keep what is readable of damaged logs and report the loss")
    p.add_argument("--force", action="store_true", help="replace an existing dataset (once the new one is complete)")
    p.add_argument("--max-depth-skew-ms", type=float, default=20.0, help="depth partner tolerance (default 20)")
    p.add_argument("--max-pose-skew-ms", type=float, default=100.0, help="TF/odometry sample tolerance (default 100)")
    p.add_argument("--max-scan-skew-ms", type=float, default=100.0, help="scan attach tolerance (default 100)")
    p.add_argument("--no-interpolate", action="store_true", help="nearest pose sample instead of interpolation")
    p.add_argument("--allow-missing-depth", action="store_true", help="keep frames without a depth match")
    p.add_argument("--workers", type=int, default=0, help="image encoder threads (default: one per core)")
    p.add_argument("--allow-empty", action="store_true",
                   help="write the dataset even when it has no frames (no camera topic, or every frame dropped)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .core import IngestOptions, ingest
    from .profile import parse_overrides
    from .sync import MS, SyncPolicy

    policy = SyncPolicy(
        max_depth_skew_ns=_skew_ns("--max-depth-skew-ms", args.max_depth_skew_ms, MS),
        max_pose_skew_ns=_skew_ns("--max-pose-skew-ms", args.max_pose_skew_ms, MS),
        max_scan_skew_ns=_skew_ns("--max-scan-skew-ms", args.max_scan_skew_ms, MS),
        require_depth=not args.allow_missing_depth,
        interpolate=not args.no_interpolate,
    )
    opts = IngestOptions(
        profile=args.profile,
        topics=parse_overrides(args.topic),
        image_codec=args.image_codec,
        policy=policy,
        salvage=args.salvage,
        force=args.force,
        mcap=args.mcap,
        quiet=args.quiet,
        workers=args.workers,
        allow_empty=args.allow_empty,
        command=["aptk", *sys.argv[1:]] if sys.argv and sys.argv[0].endswith("aptk") else None,
    )
    summary = ingest([Path(p) for p in args.logs], Path(args.out), opts)
    for line in summary.lines():
        print(line)
    return 0


def _skew_ns(flag: str, ms: float, per_ms: int) -> int:
    import math

    from ..errors import ConfigError

    if not math.isfinite(ms) or ms < 0 or ms > 3.6e6:
        raise ConfigError(f"{flag} {ms}: give a tolerance in milliseconds, from 0 up to one hour")
    return int(round(ms * per_ms))
