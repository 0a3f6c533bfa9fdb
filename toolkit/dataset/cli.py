"""``aptk dataset info|validate PATH``."""

from __future__ import annotations

import argparse


def register(sub) -> None:
    p = sub.add_parser("dataset", help="inspect and check datasets made by `aptk ingest`")
    dsub = p.add_subparsers(dest="dataset_command", metavar="SUBCOMMAND")
    i = dsub.add_parser("info", help="topics, counts, duration, rates, sync statistics, size")
    i.add_argument("path")
    i.add_argument("--json", action="store_true", help="print meta/info.json as it is")
    i.set_defaults(func=_info)
    v = dsub.add_parser("validate", help="check schemas, counts, frame references and image decoding")
    v.add_argument("path")
    v.add_argument("--full", action="store_true", help="decode every frame and read every page (default: 3 frames)")
    v.set_defaults(func=_validate)
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])


def _fmt_ns(ns) -> str:
    return "-" if ns is None else f"{ns / 1e6:.1f} ms"


def _size(root) -> int:
    return sum(f.stat().st_size for f in root.rglob("*") if f.is_file())


def info_lines(ds) -> list[str]:
    info = ds.info
    out = [f"dataset   {ds.path}  (format {info['format_version']}, {_size(ds.path) / 1e6:.1f} MB)"]
    for s in info.get("sources", []):
        out.append(f"source    {s['file']}  {s['size'] / 1e6:.1f} MB  sha256 {s['sha256'][:12]}")
    out.append(f"profile   {info.get('profile', {}).get('name', '-')}  codec {info.get('image_codec')}")
    out.append(f"duration  {ds.duration_ns / 1e9:.2f} s  (header clock {info.get('start_ns')} .. {info.get('end_ns')})")
    out.append("topics")
    for name, t in info.get("topics", {}).items():
        role = t.get("role") or "-"
        out.append(f"  {name:<44} {t['type']:<34} {t.get('count') if t.get('count') is not None else '?':>7}  {role}")
    out.append("streams")
    for name, s in info.get("streams", {}).items():
        rate = f"{s['rate_hz']:.1f} Hz" if s.get("rate_hz") else "-"
        skipped = sum((s.get("skipped") or {}).values())
        extra = f"  skipped {skipped}" if skipped else ""
        out.append(f"  {name:<14} {s['rows']:>7} rows  {rate:>9}  {s.get('file_bytes', 0) / 1e6:8.2f} MB{extra}")
    sync = info.get("sync", {})
    out.append(f"frames    {sync.get('frames', 0)} of {sync.get('rgb_messages', 0)} RGB messages"
               + (f"; dropped {', '.join(f'{k} {v}' for k, v in sync.get('dropped', {}).items())}" if sync.get("dropped") else ""))
    for k, v in (sync.get("skew") or {}).items():
        if v:
            out.append(f"  skew {k:<10} mean {_fmt_ns(v['mean_ns'])}  p50 {_fmt_ns(v['p50_ns'])}  max {_fmt_ns(v['max_ns'])}")
    pol = sync.get("policy", {})
    if pol:
        out.append(f"  policy    depth <= {_fmt_ns(pol.get('max_depth_skew_ns'))}, pose <= {_fmt_ns(pol.get('max_pose_skew_ns'))}, "
                   f"scan <= {_fmt_ns(pol.get('max_scan_skew_ns'))}, interpolate {pol.get('interpolate')}")
    for note in (info.get("clocks") or {}).get("notes", []) + sync.get("notes", []):
        out.append(f"note      {note}")
    if len(ds) == 0:
        out.append("warning   the dataset has no frames: replay has nothing to run on")
    if info.get("salvage", {}).get("damage"):
        out.append(f"salvage   {len(info['salvage']['damage'])} damaged regions, {info['salvage']['lost_bytes']} bytes lost")
    return out


def _info(args: argparse.Namespace) -> int:
    import json

    from .reader import Dataset

    ds = Dataset.open(args.path)
    if args.json:
        print(json.dumps(ds.info, indent=2))
    else:
        print("\n".join(info_lines(ds)))
    return 0


def _validate(args: argparse.Namespace) -> int:
    from .validate import validate

    problems = validate(args.path, full=args.full)
    if problems:
        for p in problems:
            print(f"invalid: {p}")
        return 1
    print(f"{args.path}: valid" + (" (every frame decoded)" if args.full else " (3 frames decoded; --full decodes all)"))
    return 0
