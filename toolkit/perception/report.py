"""``aptk perception eval``'s result: one JSON-able dict, a printed table, and metrics written back."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..atomic import write_json_atomic
from ..classes import CLASS_NAMES
from .detector import TinyDetector
from .evaluate import MIN_EVAL_PIXELS, evaluate_2d, evaluate_3d, evaluate_3d_detected, evaluate_route, inside_recall
from .lift import Lifter


def _num(x: float):
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else round(float(x), 4)


def evaluate_bank(bank, data, *, quiet: bool = False, route: bool = True) -> dict:
    two_d = evaluate_2d(bank, data, quiet=quiet)
    per_class = {}
    for c in CLASS_NAMES:
        name = c if c in two_d else next((n for n, d in two_d.items() if c in d), None)
        if name is None:
            continue
        s = two_d[name][c]
        per_class[c] = {"detector": name, "ap50": _num(s.ap50), "recall": _num(s.recall), "count": s.count,
                        "calibration": s.calibration.to_json()}
    scored = [v["ap50"] for v in per_class.values() if v["ap50"] is not None]
    general = {n: {c: {"ap50": _num(s.ap50), "recall": _num(s.recall), "count": s.count,
                       "calibration": s.calibration.to_json()} for c, s in d.items()}
               for n, d in two_d.items() if len(d) > 1}
    lifter = Lifter()
    return {
        "data": {"name": data.meta["name"], "version": data.version, "images": len(data),
                 "min_visible_pixels": MIN_EVAL_PIXELS},
        "bank": str(bank.path) if bank.path else None,
        "classes": per_class,
        "mean_ap50": _num(sum(scored) / len(scored)) if scored else None,
        "min_ap50": _num(min(scored)) if scored else None,
        "multi_class": general,
        "centroid_error_truth_boxes": evaluate_3d(data, lifter),
        "centroid_error_detected": evaluate_3d_detected(bank, data, lifter),
        "inside_containers": inside_recall(bank, data),
        "indoor_route": evaluate_route(bank) if route else None,
    }


def format_table(r: dict) -> str:
    lines = [f"held-out set {r['data']['name']} ({r['data']['version']}, {r['data']['images']} images); "
             f"objects with >= {r['data']['min_visible_pixels']} visible pixels",
             f"{'class':14s} {'detector':13s} {'AP50':>6s} {'recall':>7s} {'count':>6s}"]
    for c, v in r["classes"].items():
        ap = "  -   " if v["ap50"] is None else f"{v['ap50']:6.3f}"
        rc = "   -   " if v["recall"] is None else f"{v['recall']:7.3f}"
        lines.append(f"{c:14s} {v['detector']:13s} {ap} {rc} {v['count']:6d}")
    lines.append(f"{'mean':14s} {'':13s} {r['mean_ap50'] or 0:6.3f}   (min {r['min_ap50'] or 0:.3f})")
    for name, d in r["multi_class"].items():
        aps = [v["ap50"] for v in d.values() if v["ap50"] is not None]
        lines.append(f"multi-class detector {name!r}: mean AP50 {sum(aps) / max(1, len(aps)):.3f} over {len(aps)} classes")
    for key, label in (("centroid_error_truth_boxes", "3D centroid error, true boxes"),
                       ("centroid_error_detected", "3D centroid error, detected boxes")):
        e = r[key]
        lines.append(f"{label}: median {e['within_3m']['median_m'] * 100:.1f} cm within 3 m (n={e['within_3m']['count']}), "
                     f"{e['within_4_5m']['median_m'] * 100:.1f} cm within 4.5 m (n={e['within_4_5m']['count']})")
    ins = r["inside_containers"]
    lines.append(f"objects inside containers, seen into (>= {r['data']['min_visible_pixels']} px): "
                 f"recall {ins['recall']:.3f} (n={ins['count']})")
    rt = r.get("indoor_route")
    if rt:
        lines.append(f"indoor-controlled route ({rt['frames']} frames, whole bank): recall {rt['recall']:.3f} "
                     f"(n={rt['count']}), {rt['false_positives_per_frame']:.2f} false positives per frame")
        for oid, v in rt["inside"].items():
            lines.append(f"  {oid} (inside a box): found in {v['found']} of {v['frames_seen_into']} frames that see into it")
    return "\n".join(lines)


def record_metrics(bank, r: dict) -> None:
    """Write each tiny detector's evaluation into its metadata JSON beside the ONNX file, and its score
    calibrations (calibrate.py) into the bank config, where the pipeline reads them."""
    from .calibrate import Calibration

    for det in bank.detectors:
        if not isinstance(det, TinyDetector):
            continue
        src = r["multi_class"].get(det.name) or {c: r["classes"][c] for c in det.classes if c in r["classes"]}
        det.calibration = {c: Calibration.from_json(v["calibration"], f"evaluation of {det.name}/{c}")
                           for c, v in src.items() if v.get("calibration")}
    bank.save()
    for det in bank.detectors:
        if not isinstance(det, TinyDetector):
            continue
        meta_path = Path(det.model_path).with_suffix(".json")
        if not meta_path.is_file():
            continue
        meta = json.loads(meta_path.read_text())
        if det.name in r["multi_class"]:
            metrics = {c: {k: v for k, v in m.items() if k != "calibration"} for c, m in r["multi_class"][det.name].items()}
        else:
            metrics = {c: {k: v for k, v in r["classes"][c].items() if k not in ("detector", "calibration")} for c in det.classes
                       if c in r["classes"]}
        meta["metrics"] = {"data": r["data"], "per_class": metrics}
        write_json_atomic(meta_path, meta)
