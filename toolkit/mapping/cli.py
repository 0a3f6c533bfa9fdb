"""``aptk map eval``: map a dataset with AP or EP perception and score the map against ground truth."""

from __future__ import annotations

import json
import sys


def register(subparsers) -> None:
    p = subparsers.add_parser("map", help="semantic mapping: evaluate maps against ground truth")
    sub = p.add_subparsers(dest="map_command", metavar="SUBCOMMAND")
    e = sub.add_parser(
        "eval",
        help="map a dataset and score it (objects, positions, relations, trajectory, target NLL)",
        description="Run the pipeline core over a dataset (the dataset's instructions, adaptive (ap) or "
        "exhaustive (ep) perception, re-analysis of stored frames, the semantic map; no behaviors) and score "
        "the highest-weight particle against the dataset's ground truth (/sim/world). Frames before the "
        "first instruction are not mapped.",
    )
    e.add_argument("dataset", help="dataset directory (made by aptk ingest)")
    e.add_argument("--mode", choices=("ap", "ep"), default="ap", help="adaptive or exhaustive perception (default ap)")
    e.add_argument("--instruction", action="append", default=None,
                   help="instruction given at the start (repeatable); default: the dataset's /instruction messages")
    e.add_argument("--particles", type=int, default=10, help="particles (default 10)")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--max-frames", type=int, default=None, help="stop after this many frames")
    e.add_argument("--bank", default=None, help="detector bank yaml (default models/detectors/bank.yaml)")
    e.add_argument("--detections", choices=("bank", "truth"), default="bank",
                   help="'truth': the recorded /sim/ground_truth boxes stand in for the detectors (scores the map "
                        "apart from detector errors; AP still runs only the instruction's classes)")
    e.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    e.add_argument("--quiet", action="store_true")
    e.set_defaults(func=_eval)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def _eval(args) -> int:
    from .run import evaluate_dataset

    res = evaluate_dataset(
        args.dataset, mode=args.mode, instructions=args.instruction, particles=args.particles, seed=args.seed,
        max_frames=args.max_frames, bank_path=args.bank, quiet=args.quiet or args.json, detections=args.detections,
    )
    if args.json:
        json.dump(res, sys.stdout)
        sys.stdout.write("\n")
    else:
        print(format_report(res))
    return 0


def _f(v, spec=".3f") -> str:
    return "-" if v is None else format(v, spec)


def format_report(r: dict) -> str:
    o, rel, tr, tg, tm = r["objects"], r["relations"], r["trajectory"], r["target"], r["timing"]
    nll = tg["nll_per_frame"]
    lines = [
        f"dataset {r['dataset']}  mode {r['mode']}  particles {r['particles']}  frames {r['frames']} "
        f"(+{r.get('skipped_frames', 0)} before the first instruction)  detections {r['detections']}",
        f"detectors {', '.join(r['detectors']) or '-'}  mapped {', '.join(r['mapped_classes']) or '-'}",
        f"objects    precision {_f(o['precision'])}  recall {_f(o['recall'])}  "
        f"recall(observed) {_f(o['recall_observed'])}"
        f"  ({o['matched']} matched of {o['predicted']} mapped, {o['truth']} true, {o['hypothesized']} hypothesized)",
        f"positions  rmse {_f(r['position_rmse_m'])} m",
        f"relations  precision {_f(rel['precision'])}  recall {_f(rel['recall'])}  "
        f"({rel['correct']} of {rel['predicted']} mapped, {rel['truth']} true)",
        f"trajectory rmse {_f(tr['rmse_m'])} m  (poses the frames carry: {_f(tr['believed_rmse_m'])} m)",
    ]
    have = [i for i, v in enumerate(nll) if v is not None]
    if have:
        step = max(1, len(have) // 8)
        idx = sorted(set(have[::step]) | {have[-1]})
        marks = "  ".join(f"{i}:{nll[i]:.2f}" for i in idx)
        segs = ", ".join(f"{s['id']} from frame {s['from_frame']}" for s in tg.get("segments", []))
        lines.append(f"target NLL {segs or tg['id']}: per frame {marks}")
    lines.append(
        f"timing     map update {tm['map_update_mean_s'] * 1e3:.2f} ms/frame (max {tm['map_update_max_s'] * 1e3:.2f})"
        f"  detect {tm['detect_mean_s'] * 1e3:.1f} ms/frame  re-analysis {tm['reanalysis_s']:.2f} s"
    )
    return "\n".join(lines)
