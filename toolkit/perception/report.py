"""``aptk perception eval``'s result: one JSON-able dict, a printed table, and metrics written back."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

from ..atomic import write_json_atomic
from ..classes import CLASS_NAMES
from .detector import TinyDetector
from .evaluate import MIN_EVAL_PIXELS, CachedDetections, evaluate_2d, evaluate_3d, evaluate_3d_detected, evaluate_route, inside_recall
from .lift import Lifter


# Targets on the out-of-generator set (issue 19): every class with at least this many objects
TARGET_RECALL, TARGET_PRECISION, TARGET_MIN_COUNT = 0.9, 0.8, 10


def _num(x: float):
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else round(float(x), 4)


def _per_class(two_d: dict) -> dict:
    """Each class scored with the detector the bank selects for it alone (its per-class one)."""
    per_class = {}
    for c in CLASS_NAMES:
        name = c if c in two_d else next((n for n, d in two_d.items() if c in d), None)
        if name is None:
            continue
        s = two_d[name][c]
        per_class[c] = {"detector": name, "ap50": _num(s.ap50), "recall": _num(s.recall),
                        "precision": _num(s.precision), "count": s.count, "false_positives": s.false_positives,
                        "false_on": dict(sorted((s.false_on or {}).items(), key=lambda kv: -kv[1]))}
    return per_class


def _bank_false_positives(two_d: dict, images: int) -> float:
    """False positives per frame of the whole bank (every detector, as EP runs them)."""
    return sum(s.false_positives for d in two_d.values() for s in d.values()) / max(1, images)


def _multi_class(two_d: dict) -> dict:
    """Per-class scores of the multi-class detectors (the general one)."""
    return {n: {c: {"ap50": _num(s.ap50), "recall": _num(s.recall), "precision": _num(s.precision),
                    "count": s.count, "false_positives": s.false_positives} for c, s in d.items()}
            for n, d in two_d.items() if len(d) > 1}


def evaluate_outside(bank, data, *, quiet: bool = False) -> dict:
    """The out-of-generator set (outside.py): per-class AP50, recall and precision at the operating
    point, what the false positives lie on, false positives per frame of the whole bank, and which
    classes with at least TARGET_MIN_COUNT objects miss the recall / precision targets."""
    # calibrations come from the calibration set; the depth check is the bank's, as the pipeline applies it
    two_d = evaluate_2d(bank, data, quiet=quiet, sizes=False, verifier=bank.verifier)
    per_class = _per_class(two_d)
    failing = sorted(c for c, v in per_class.items() if v["count"] >= TARGET_MIN_COUNT and (
        (v["recall"] or 0) < TARGET_RECALL or (v["precision"] or 0) < TARGET_PRECISION))
    scored = [v for v in per_class.values() if v["count"] >= TARGET_MIN_COUNT]
    return {
        "data": {"name": data.meta["name"], "version": data.version, "images": len(data),
                 "worlds": data.meta.get("worlds", [])},
        "classes": per_class,
        "mean_precision": _num(sum(v["precision"] or 0 for v in scored) / len(scored)) if scored else None,
        "mean_recall": _num(sum(v["recall"] or 0 for v in scored) / len(scored)) if scored else None,
        "false_positives_per_frame": _num(_bank_false_positives(two_d, len(data))),
        "multi_class": _multi_class(two_d),
        "targets": {"recall": TARGET_RECALL, "precision": TARGET_PRECISION, "min_count": TARGET_MIN_COUNT,
                    "failing": failing},
        "depth_check": bank.verifier is not None,
        "without_depth_check": _unchecked(bank, data, quiet) if bank.verifier is not None else None,
    }


def _unchecked(bank, data, quiet: bool) -> dict:
    """The same set's bank-wide figures with the detectors alone (no depth check), for comparison."""
    two_d = evaluate_2d(bank, data, quiet=quiet, sizes=False)
    scored = [v for v in _per_class(two_d).values() if v["count"] >= TARGET_MIN_COUNT]
    return {"mean_ap50": _num(sum(v["ap50"] or 0 for v in scored) / len(scored)) if scored else None,
            "mean_precision": _num(sum(v["precision"] or 0 for v in scored) / len(scored)) if scored else None,
            "mean_recall": _num(sum(v["recall"] or 0 for v in scored) / len(scored)) if scored else None,
            "false_positives_per_frame": _num(_bank_false_positives(two_d, len(data)))}


# Operating thresholds tried on the calibration set, and the recall a higher threshold may give up
# there. Giving up more (a fifth of it) halved the false positives but cost the closed loop: the map's
# miss model expects the detectors' recall (docs/perception.md, "The third round").
THRESHOLD_GRID = tuple(round(0.3 + 0.05 * k, 2) for k in range(9))  # 0.3 .. 0.7
RECALL_GIVE = 0.02


def pick_threshold(bank, data, name: str, keep: float | None = None) -> float:
    """The highest threshold of THRESHOLD_GRID whose recall on ``data`` is within RECALL_GIVE of the
    recall at the lowest (fewer false positives for the same objects found), or, with ``keep``, at least
    that share of it (precision bought with recall)."""
    def recall(t: float) -> float:
        scores = evaluate_2d(bank, data, detectors=[name], thresholds={name: t}, sizes=False, quiet=True)[name]
        found = sum(s.recall * s.count for s in scores.values() if s.count)
        return found / max(1, sum(s.count for s in scores.values()))

    base = recall(THRESHOLD_GRID[0])
    floor = base - RECALL_GIVE if keep is None else keep * base
    best = THRESHOLD_GRID[0]
    for t in THRESHOLD_GRID[1:]:
        if recall(t) < floor:
            break
        best = t
    return best


def fit_operating_points(bank, data, *, calib_data=None, quiet: bool = False, calibrations: bool = True,
                         recall_keep: float | None = None) -> dict:
    """Each per-class detector's operating threshold, picked on ``data`` (data.CALIB: domain-randomized
    scenes no detector was trained or selected on; pick_threshold; the multi-class general detector keeps
    its own: raised on this rule, 0.30 -> 0.35, it cost the closed loop), then, with ``calibrations``,
    every tiny detector's score calibration (with its size model) at that threshold, fitted on
    ``calib_data`` (data.CALIB_DEFAULT: default-look scenes, also never trained or selected on; default
    ``data``), on the detections the bank's depth check keeps where it has one. With ``recall_keep``
    every tiny detector's threshold, the general one's too, is the highest keeping that share of its recall
    at the lowest (pick_threshold's ``keep``). Both are set on the bank's detectors (``bank.save()`` writes
    them); returns them as JSON, {"data", "rule", "calibration_data",
    "thresholds", "detectors": {name: {class: calibration}}} ("detectors" empty and no "calibration_data"
    without ``calibrations``: the bank keeps the ones it has, with their ``recall`` re-measured on ``calib_data``
    at the new thresholds, "recall_data")."""
    from .calibrate import Calibration

    names = [d.name for d in bank.detectors if isinstance(d, TinyDetector)]
    thresholds = {}
    for n in names:
        det = bank.get(n)
        if recall_keep is not None:
            det.threshold = pick_threshold(bank, data, n, keep=recall_keep)
        elif len(det.classes) == 1:
            det.threshold = pick_threshold(bank, data, n)
        thresholds[n] = det.threshold
    out: dict = {"data": _set_info(data), "rule": {"recall_give": RECALL_GIVE} if recall_keep is None else
                 {"recall_keep": recall_keep}, "thresholds": thresholds, "detectors": {}}
    cdata = data if calib_data is None else calib_data
    two_d = evaluate_2d(bank, cdata, quiet=quiet, sizes=calibrations, verifier=bank.verifier)  # as the map meets them
    if calibrations:
        cals = {n: {c: s.calibration.to_json() for c, s in d.items()} for n, d in two_d.items()}
        for n, d in cals.items():
            bank.get(n).calibration = {c: Calibration.from_json(v, f"calibration of {n}/{c}") for c, v in d.items()}
        out |= {"calibration_data": _set_info(cdata), "detectors": cals}
    else:  # the score calibrations stay; each one's recall (the map's detection probability) is re-measured
        _set_recalls(bank, two_d)
    out["recall_data"] = _set_info(cdata)
    return out


def _set_recalls(bank, two_d: dict) -> None:
    """Keep each detector's score calibrations, with the recall ``evaluate_2d`` measured for each class."""
    for n, d in two_d.items():
        det = bank.get(n)
        det.calibration = {c: replace(v, recall=d[c].calibration.recall) if c in d else v
                           for c, v in det.calibration.items()}


def _set_info(data) -> dict:
    return {"name": data.meta["name"], "version": data.version, "images": len(data)}


def evaluate_bank(bank, data, *, quiet: bool = False, route: bool = True, outside=None) -> dict:
    """The generated held-out set ``data`` (AP50, recall, precision, 3D), the out-of-generator set
    ``outside`` when given, and the indoor route, at the bank's operating points."""
    two_d = evaluate_2d(bank, data, quiet=quiet, sizes=False, verifier=bank.verifier)  # calibrations: the calibration set
    per_class = _per_class(two_d)
    scored = [v["ap50"] for v in per_class.values() if v["ap50"] is not None]
    general = _multi_class(two_d)
    lifter = Lifter()
    cached = CachedDetections(bank, data)
    out = {
        "data": {"name": data.meta["name"], "version": data.version, "images": len(data),
                 "min_visible_pixels": MIN_EVAL_PIXELS},
        "bank": str(bank.path) if bank.path else None,
        "classes": per_class,
        "mean_ap50": _num(sum(scored) / len(scored)) if scored else None,
        "min_ap50": _num(min(scored)) if scored else None,
        "false_positives_per_frame": _num(_bank_false_positives(two_d, len(data))),
        "multi_class": general,
        "depth_check": bank.verifier is not None,
        "without_depth_check": _unchecked(bank, data, quiet) if bank.verifier is not None else None,
        "centroid_error_truth_boxes": evaluate_3d(data, lifter),
        "centroid_error_detected": evaluate_3d_detected(bank, data, lifter, cached=cached),
        "inside_containers": inside_recall(bank, data, cached=cached),
        "indoor_route": evaluate_route(bank) if route else None,
        "outside": evaluate_outside(bank, outside, quiet=quiet) if outside is not None else None,
    }
    return out


def _class_lines(classes: dict, fp: bool) -> list[str]:
    lines = [f"{'class':14s} {'detector':13s} {'AP50':>6s} {'recall':>7s} {'prec.':>6s} {'count':>6s}"
             + (f" {'FP':>5s}  false positives on" if fp else "")]
    for c, v in classes.items():
        ap = "  -   " if v["ap50"] is None else f"{v['ap50']:6.3f}"
        rc = "   -   " if v["recall"] is None else f"{v['recall']:7.3f}"
        pr = "  -   " if v["precision"] is None else f"{v['precision']:6.3f}"
        line = f"{c:14s} {v['detector']:13s} {ap} {rc} {pr} {v['count']:6d}"
        if fp:
            top = ", ".join(f"{k} {n}" for k, n in list(v["false_on"].items())[:3])
            line += f" {v['false_positives']:5d}  {top}"
        lines.append(line)
    return lines


def _check_line(r: dict) -> str:
    """Whether the figures above are with the bank's depth check, and the same set without it."""
    u = r.get("without_depth_check")
    if not r.get("depth_check") or not u:
        return "no depth check in this bank: the figures are the detectors' alone"
    return (f"with the bank's depth check (as the pipeline); the detectors alone: mean AP50 {u['mean_ap50'] or 0:.3f}, "
            f"mean recall {u['mean_recall'] or 0:.3f}, mean precision {u['mean_precision'] or 0:.3f}, "
            f"{u['false_positives_per_frame']:.2f} false positives per frame")


def fit_depth_check(bank, fit_sets, recall_data, *, keep: float, quiet: bool = False) -> dict:
    """Fit the bank's depth check (verify.fit) on the detections at the operating thresholds in
    ``fit_sets`` (the calibration sets: never trained or selected on), set it on the bank, and measure
    each calibration's recall (the map's detection probability) with it on ``recall_data``; returns what
    was fitted, as JSON."""
    from . import verify

    records = [r for d in fit_sets for r in verify.collect(bank, d)]
    bank.verifier = ver = verify.fit(records, keep)
    _set_recalls(bank, evaluate_2d(bank, recall_data, quiet=quiet, sizes=False, verifier=ver))
    per_class = {}
    for c in sorted(ver.threshold):
        mine = [(f, t, m) for cc, f, t, m in records if cc == c]
        kept = [ver.p_real(c, f) >= ver.threshold[c] for f, _, _ in mine]
        per_class[c] = {"threshold": round(ver.threshold[c], 4), "detections": len(mine),
                        "matched": sum(m for _, _, m in mine), "matched_kept": sum(k and m for k, (_, _, m) in zip(kept, mine)),
                        "false": sum(not t for _, t, _ in mine), "false_kept": sum(k and not t for k, (_, t, _) in zip(kept, mine))}
    return {"data": [_set_info(d) for d in fit_sets], "recall_data": _set_info(recall_data), "keep": keep,
            "detections": len(records), "classes": per_class}


def format_table(r: dict) -> str:
    lines = [f"held-out set {r['data']['name']} ({r['data']['version']}, {r['data']['images']} images); "
             f"objects with >= {r['data']['min_visible_pixels']} visible pixels; recall and precision at each "
             "detector's operating threshold"]
    lines += _class_lines(r["classes"], fp=False)
    lines.append(f"{'mean':14s} {'':13s} {r['mean_ap50'] or 0:6.3f}   (min {r['min_ap50'] or 0:.3f}); "
                 f"whole bank {r['false_positives_per_frame']:.2f} false positives per frame")
    lines.append(_check_line(r))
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
        by = rt.get("false_positives_by_detector") or {}
        if by:
            lines.append("  false positives by detector: " + ", ".join(f"{n} {k}" for n, k in by.items()))
        for oid, v in rt["inside"].items():
            lines.append(f"  {oid} (inside a box): found in {v['found']} of {v['frames_seen_into']} frames that see into it")
    o = r.get("outside")
    if o:
        t = o["targets"]
        lines.append("")
        lines.append(f"out-of-generator set {o['data']['name']} ({o['data']['version']}, {o['data']['images']} images "
                     f"of {len(o['data']['worlds'])} hand-written worlds)")
        lines += _class_lines(o["classes"], fp=True)
        lines.append(f"classes with >= {t['min_count']} objects: mean recall {o['mean_recall'] or 0:.3f}, mean precision "
                     f"{o['mean_precision'] or 0:.3f}; whole bank {o['false_positives_per_frame']:.2f} false positives per frame")
        lines.append(f"below recall {t['recall']} or precision {t['precision']}: "
                     + (", ".join(t["failing"]) if t["failing"] else "none"))
        lines.append(_check_line(o))
        for name, d in (o.get("multi_class") or {}).items():
            n = max(1, len(d))
            lines.append(f"multi-class detector {name!r} here: mean AP50 {sum(v['ap50'] or 0 for v in d.values()) / n:.3f}, "
                         f"mean recall {sum(v['recall'] or 0 for v in d.values()) / n:.3f}, "
                         f"{sum(v['false_positives'] for v in d.values()) / max(1, o['data']['images']):.2f} false positives per frame")
    cal = r.get("calibration")
    if cal:
        d = cal["data"]
        lines.append(f"operating thresholds picked{'' if cal['detectors'] else ' (calibrations kept)'} on {d['name']} "
                     f"({d['version']}, {d['images']} images): "
                     + ", ".join(f"{n} {t:.2f}" for n, t in cal["thresholds"].items() if t != THRESHOLD_GRID[0]))
        c = cal["recall_data"]
        lines.append(f"calibrations {'fitted' if cal['detectors'] else 'kept, their recalls measured'} on "
                     f"{c['name']} ({c['version']}, {c['images']} images)")
    return "\n".join(lines)


def record_metrics(bank, r: dict) -> None:
    """Write the bank (with the operating thresholds and calibrations ``fit_operating_points`` set on
    it, ``r["calibration"]``) and each tiny detector's evaluation into its metadata JSON."""
    from ..errors import PerceptionError

    cal = r.get("calibration")
    if not cal:
        raise PerceptionError("the evaluation holds no calibrations (fit them on the calibration set) to record")
    bank.save()
    for det in bank.detectors:
        if not isinstance(det, TinyDetector):
            continue
        meta_path = Path(det.model_path).with_suffix(".json")
        if not meta_path.is_file():
            continue
        meta = json.loads(meta_path.read_text())
        keep = ("ap50", "recall", "precision", "count", "false_positives")
        if det.name in r["multi_class"]:
            metrics = {c: {k: v for k, v in m.items() if k in keep} for c, m in r["multi_class"][det.name].items()}
        else:
            metrics = {c: {k: v for k, v in r["classes"][c].items() if k in keep} for c in det.classes
                       if c in r["classes"]}
        # a calibration kept (--keep-calibrations) keeps the record of the data it was fitted on; a new
        # detector's file has none: its calibration in bank.yaml is the one of the detector it replaced
        fitted_on = cal["calibration_data"] if det.name in cal["detectors"] else meta.get("metrics", {}).get(
            "calibration_data", {"note": "kept from an earlier record (bank.yaml): fitted on the generated held-out set, "
                                 "for a retrained detector on the one it replaced"})
        meta["metrics"] = {"data": r["data"], "per_class": metrics, "thresholds_data": cal["data"],
                           "recall_data": cal["recall_data"],
                           **({"calibration_data": fitted_on} if fitted_on else {})}
        o = r.get("outside")
        if o and det.name in (o.get("multi_class") or {}):
            meta["metrics"]["outside"] = {"data": o["data"], "per_class": o["multi_class"][det.name]}
        elif o and det.name not in r["multi_class"]:
            meta["metrics"]["outside"] = {"data": o["data"], "per_class": {
                c: {k: v for k, v in o["classes"][c].items() if k in keep + ("false_on",)}
                for c in det.classes if c in o["classes"]}}
        write_json_atomic(meta_path, meta)
