"""``aptk perception (train|eval|profile|detect)``: the detector bank's commands."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from ..resources import DETECTORS_DIR

DEFAULT_DIR = DETECTORS_DIR


def register(sub) -> None:
    p = sub.add_parser("perception", help="detector bank: train, evaluate, profile, detect")
    ps = p.add_subparsers(dest="perception_command", metavar="SUBCOMMAND")

    t = ps.add_parser("train", help="render training data (cached) and train the bank's detectors")
    t.add_argument("--classes", nargs="+", metavar="CLASS", help="per-class detectors to train (default: all 20); general: the multi-class one, in that place")
    t.add_argument("--no-general", action="store_true", help="skip the multi-class general detector")
    t.add_argument("--out", type=Path, default=DEFAULT_DIR, help="output folder (default: models/detectors)")
    t.add_argument("--steps", type=int, help="training steps per per-class detector")
    t.add_argument("--seed", type=int, default=0, help="base seed (each detector derives its own)")
    t.add_argument("--smoke", action="store_true",
                   help="tiny data and a few steps (ball, box and general unless --classes): checks the pipeline in seconds")
    t.add_argument("--jobs", type=int, default=1, help="fine-tune in this many processes (one torch thread each)")
    t.add_argument("--quiet", action="store_true")
    t.set_defaults(func=_train)

    e = ps.add_parser("eval", help="AP50 / recall / precision per class on the generated and the out-of-generator "
                                   "held-out sets, false positives per frame, 3D centroid error, contained objects")
    e.add_argument("--bank", type=Path, help="bank.yaml (default: models/detectors/bank.yaml)")
    e.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    e.add_argument("--smoke", action="store_true", help="evaluate on the tiny smoke sets")
    e.add_argument("--outside", type=Path, metavar="DIR",
                   help="folder of hand-written held-out worlds with a manifest.yaml (default: the bundled ones)")
    e.add_argument("--no-outside", action="store_true", help="skip the out-of-generator set")
    e.add_argument("--record", action="store_true",
                   help="pick the operating thresholds on the domain-randomized calibration set (calib) and fit the "
                        "score calibrations on the default-look one (calib-default), write them into bank.yaml and "
                        "the metrics into each detector's metadata JSON")
    e.add_argument("--keep-calibrations", action="store_true",
                   help="with --record: keep the bank's score calibrations; pick and write the operating thresholds "
                        "and re-measure each calibration's recall (on calib-default) only")
    e.add_argument("--recall-keep", type=float, metavar="SHARE",
                   help="with --record: each detector's threshold (the general one's too) is the highest keeping this "
                        "share of its recall at 0.30 on calib (default: the highest within 0.02 of it; the general "
                        "detector keeps its own)")
    e.add_argument("--save", type=Path, metavar="FILE", help="also write the result as JSON to FILE")
    e.add_argument("--force", action="store_true", help="replace an existing --save file")
    e.add_argument("--quiet", action="store_true")
    e.set_defaults(func=_eval)

    v = ps.add_parser("fit-verifier", help="fit the bank's depth check on the calibration sets' detections and write "
                                           "it into bank.yaml (the pipeline's lifter then drops what it rejects)")
    v.add_argument("--bank", type=Path, help="bank.yaml (default: models/detectors/bank.yaml)")
    v.add_argument("--keep", type=float, default=None, metavar="SHARE",
                   help="share of each class's true detections on the calibration sets its threshold keeps (default 0.95)")
    v.add_argument("--remove", action="store_true", help="take the depth check out of the bank instead")
    v.add_argument("--smoke", action="store_true", help="fit on the tiny smoke sets (checks the command, not a model to keep)")
    v.add_argument("--json", action="store_true", help="print what was fitted as one JSON object")
    v.add_argument("--quiet", action="store_true")
    v.set_defaults(func=_fit_verifier)

    f = ps.add_parser("profile", help="measure detector costs and the thread setting; write them into bank.yaml")
    f.add_argument("--bank", type=Path)
    f.add_argument("--frames", type=int, default=20, help="held-out frames to time on")
    f.add_argument("--json", action="store_true")
    f.add_argument("--dry-run", action="store_true", help="measure and print, do not write bank.yaml")
    f.set_defaults(func=_profile)

    d = ps.add_parser("detect", help="run detectors on an image or a simulated view; print detections (and 3D)")
    d.add_argument("--bank", type=Path)
    src = d.add_mutually_exclusive_group(required=True)
    src.add_argument("--image", type=Path, help="an RGB image file (PNG / JPEG)")
    src.add_argument("--world", help="a bundled world name or world file: render the robot's view")
    d.add_argument("--pose", nargs=3, type=float, metavar=("X", "Y", "YAW"), help="robot pose in the world (default: its start)")
    sel = d.add_mutually_exclusive_group()
    sel.add_argument("--detectors", nargs="+", metavar="NAME", help="run these detectors")
    sel.add_argument("--classes", nargs="+", metavar="CLASS", help="run the cheapest cover of these classes (AP)")
    d.add_argument("--json", action="store_true")
    d.set_defaults(func=_detect)
    p.set_defaults(func=lambda a: (p.print_help(), 0)[1])


def _train(args) -> int:
    from .train import SMOKE_CONFIG, TrainConfig, train_bank
    from . import data as D

    classes = args.classes
    if args.smoke:
        cfg = SMOKE_CONFIG
        spec = D.SMOKE
        classes = classes or ["ball", "box"]  # the 18 smoke images do not hold every class
    else:
        cfg = TrainConfig(seed=args.seed) if args.steps is None else TrainConfig(steps=args.steps, seed=args.seed)
        spec = D.TRAIN
    if args.smoke and args.seed:
        cfg = TrainConfig(**{**cfg.to_json(), "seed": args.seed})
    log = (lambda *a, **k: None) if args.quiet else (lambda *a, **k: print(*a, **k, file=sys.stderr))
    res = train_bank(args.out, classes, general=not args.no_general, cfg=cfg, train_spec=spec,
                     quiet=args.quiet, jobs=args.jobs, log=log)
    if not args.quiet:
        print(f"wrote {len(res)} detectors and {args.out / 'bank.yaml'}")
    return 0


def _eval(args) -> int:
    from . import data as D
    from .bank import DetectorBank
    from ..errors import PerceptionError
    from .report import evaluate_bank, fit_operating_points, format_table, record_metrics

    if args.recall_keep is not None and not (args.record and 0.0 < args.recall_keep <= 1.0):
        raise PerceptionError(f"--recall-keep needs --record and a share in (0, 1], got {args.recall_keep}")
    if args.save:  # before minutes of evaluation
        from ..atomic import check_output_path

        check_output_path(args.save, what="--save", force=args.force)
    bank = DetectorBank.load(args.bank)
    quiet = args.quiet or args.json
    spec = D.SMOKE_EVAL if args.smoke else D.EVAL
    outside = None
    if not args.no_outside and (args.outside is not None or not args.smoke):
        from .outside import build_outside

        outside = build_outside(folder=args.outside, quiet=quiet)
    calibration = None
    if args.record:  # operating points first: the evaluation below is at the thresholds it writes
        calib_default = D.build(D.SMOKE_CALIB_DEFAULT if args.smoke else D.CALIB_DEFAULT, quiet=quiet)
        calibration = fit_operating_points(bank, D.build(D.SMOKE_CALIB if args.smoke else D.CALIB, quiet=quiet),
                                           calib_data=calib_default, quiet=quiet, recall_keep=args.recall_keep,
                                           calibrations=not args.keep_calibrations)
    result = evaluate_bank(bank, D.build(spec, quiet=quiet), quiet=quiet, outside=outside)
    if calibration is not None:
        result["calibration"] = calibration
    if args.record:
        record_metrics(bank, result)
    if args.save:
        from ..atomic import write_json_atomic

        write_json_atomic(args.save, result)
    if args.json:
        print(json.dumps(result, sort_keys=False))
    else:
        print(format_table(result))
    return 0


def _fit_verifier(args) -> int:
    from . import data as D
    from .bank import DetectorBank
    from .report import fit_depth_check
    from .verify import KEEP
    from ..errors import PerceptionError

    keep = KEEP if args.keep is None else args.keep
    if not 0.0 < keep <= 1.0:
        raise PerceptionError(f"--keep must be a share in (0, 1], got {keep}")
    if args.remove and args.keep is not None:
        raise PerceptionError("--remove takes no --keep")
    bank = DetectorBank.load(args.bank)
    quiet = args.quiet or args.json
    if args.remove:
        bank.verifier = None
        path = bank.save()
        print(json.dumps({"bank": str(path), "depth_check": False}) if args.json else f"depth check removed from {path}")
        return 0
    calib = D.build(D.SMOKE_CALIB if args.smoke else D.CALIB, quiet=quiet)
    calib_default = D.build(D.SMOKE_CALIB_DEFAULT if args.smoke else D.CALIB_DEFAULT, quiet=quiet)
    out = fit_depth_check(bank, [calib, calib_default], calib_default, keep=keep, quiet=quiet)
    out["bank"] = str(bank.save())
    if args.json:
        print(json.dumps(out))
    else:
        print(f"depth check fitted on {out['detections']} detections of "
              + ", ".join(f"{d['name']} ({d['images']} images)" for d in out["data"])
              + f", keeping {keep:.2f} of each class's true detections there; written to {out['bank']}")
        print(f"{'class':14s} {'threshold':>9s} {'true kept':>12s} {'false kept':>14s}")
        for c, v in out["classes"].items():
            print(f"{c:14s} {v['threshold']:9.3f} {v['matched_kept']:5d} / {v['matched']:<5d} {v['false_kept']:6d} / {v['false']:<6d}")
    return 0


def _profile(args) -> int:
    import numpy as np

    from . import data as D
    from .bank import DetectorBank
    from .profile import profile_bank

    bank = DetectorBank.load(args.bank)
    ev = D.build(D.EVAL, quiet=True)
    idx = np.linspace(0, len(ev) - 1, max(1, args.frames)).astype(int)
    images = [np.asarray(ev.images[i]) for i in idx]
    log = (lambda *a, **k: None) if args.json else print
    res = profile_bank(bank, images, log=log)
    if not args.dry_run:
        path = bank.save()
        if not args.json:
            print(f"wrote costs and runtime into {path}")
    if args.json:
        print(json.dumps(res))
    return 0


def _detect(args) -> int:
    import numpy as np

    from ..errors import PerceptionError
    from .bank import DetectorBank
    from .select import select_detectors

    bank = DetectorBank.load(args.bank)
    if args.detectors:
        names = list(args.detectors)
        uncovered: list[str] = []
    elif args.classes:
        s = select_detectors(bank, args.classes)
        names, uncovered = list(s.detectors), sorted(s.uncovered)
    else:
        names, uncovered = list(bank.names), []
    frame = None
    if args.image:
        import cv2

        img = cv2.imread(str(args.image), cv2.IMREAD_COLOR)
        if img is None:
            raise PerceptionError(f"cannot read image {args.image}; give a PNG or JPEG file")
        rgb = np.ascontiguousarray(img[:, :, ::-1])
    else:
        from ..messages import Frame
        from ..sim.camera import camera_in_base, default_intrinsics
        from ..sim.render import Renderer
        from ..sim.world import load_world
        from ..transforms import Transform

        world = load_world(args.world)
        pose = args.pose or (world.robot_start.x, world.robot_start.y, world.robot_start.yaw)
        base = Transform.from_xy_yaw(*pose)
        cam = base @ camera_in_base()
        k = default_intrinsics()
        res = Renderer(world, k, seed=0).render(cam)
        rgb = res.rgb
        frame = Frame(0, k, cam, base, res.rgb, res.depth)
    dets = bank.detect(rgb, names)
    obs = []
    if frame is not None:
        from .lift import Lifter

        obs = Lifter(size_evidence=bank.size_evidence, verify=bank.checked).lift(frame, dets)
    if args.json:
        print(json.dumps({
            "detectors": names, "uncovered": uncovered,
            "detections": [{"class": d.class_name, "box": [round(v, 1) for v in d.box], "score": round(d.score, 3),
                            "detector": d.detector} for d in dets],
            "observations": [{"class": o.class_name, "centroid": [round(float(v), 3) for v in o.centroid],
                              "range_m": round(o.range_m, 3)} for o in obs],
        }))
        return 0
    print(f"detectors: {' '.join(names)}" + (f"  (no detector for: {' '.join(uncovered)})" if uncovered else ""))
    # the lifter hands back the detection with its width evidence added: match on detector, class, box
    lifted = {(o.detection.detector, o.class_name, o.detection.box): o for o in obs if o.detection is not None}
    for d in dets:
        line = f"  {d.class_name:13s} {d.score:5.2f}  box {d.box[0]:6.1f} {d.box[1]:6.1f} {d.box[2]:6.1f} {d.box[3]:6.1f}  [{d.detector}]"
        o = lifted.get((d.detector, d.class_name, d.box))
        if o is not None:
            p_true = o.detection.p_true
            line += f"  map ({o.centroid[0]:.2f}, {o.centroid[1]:.2f}, {o.centroid[2]:.2f}) at {o.range_m:.2f} m" + (
                f"  P(real) {p_true:.2f}" if p_true is not None else "")
        print(line)
    if not dets:
        print("  no detections")
    return 0
