"""Command line of the language area: ``aptk parse``, ``aptk nlu (train|eval|infer)`` and
``aptk corpus (validate|build|augment|import-h2sl|export-h2sl)``. Heavy imports happen in handlers."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("parse", help="parse an instruction into a bracketed constituency tree")
    p.add_argument("text", help="the instruction, e.g. 'pick up the crackers box inside the box'")
    p.add_argument("--models", default=None, help="model directory holding parser.json (default models/nlu)")
    p.add_argument("--json", action="store_true", help="print the tree and warnings as JSON")
    p.set_defaults(func=_parse)

    nlu = sub.add_parser("nlu", help="train, evaluate and run the language grounding models").add_subparsers(dest="nlu_cmd", metavar="COMMAND")
    t = nlu.add_parser("train", help="train the perception, annotation and behavior models and the parser")
    t.add_argument("--corpus", default=None, help="corpus directory (default corpus/base)")
    t.add_argument("--out", default=None, help="output model directory (default models/nlu)")
    t.add_argument("--augment", type=int, default=None, metavar="N", help="variants per base instruction (default 8)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--json", action="store_true", help="print the training figures as JSON")
    t.add_argument("--quiet", action="store_true")
    t.set_defaults(func=_train)
    e = nlu.add_parser("eval", help="cross-validated root and complete accuracy per model")
    e.add_argument("--corpus", default=None)
    e.add_argument("--folds", type=int, default=5)
    e.add_argument("--augment", type=int, default=None, metavar="N")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--beam", type=int, default=1)
    e.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    e.add_argument("--quiet", action="store_true")
    e.set_defaults(func=_eval)
    i = nlu.add_parser("infer", help="ground one instruction: detectors, annotations and (with a world) the behavior")
    i.add_argument("text", nargs="?", default=None)
    i.add_argument("--tree", default=None, help="a bracketed parse tree instead of text")
    g = i.add_mutually_exclusive_group()
    g.add_argument("--world", default=None, help="a corpus world (corpus/worlds) or a bundled simulator world")
    g.add_argument("--world-file", default=None, help="a world spec file")
    i.add_argument("--models", default=None)
    i.add_argument("--top", type=int, default=3, help="behaviors listed beside the best one")
    i.add_argument("--json", action="store_true")
    i.set_defaults(func=_infer)

    c = sub.add_parser("corpus", help="validate, build, augment and convert the instruction corpus").add_subparsers(dest="corpus_cmd", metavar="COMMAND")
    v = c.add_parser("validate", help="check every corpus file (tree, groundings, layers) and name file and field")
    v.add_argument("path", nargs="?", default=None, help="corpus directory or file (default corpus/base)")
    v.add_argument("--json", action="store_true")
    v.set_defaults(func=_validate)
    b = c.add_parser("build", help="write corpus files from the compact hand-written source")
    b.add_argument("--source", default=None, help="source file (default corpus/source/base.txt)")
    b.add_argument("--out", default=None, help="corpus directory (default corpus/base)")
    b.add_argument("--force", action="store_true", help=FORCE_HELP)
    b.set_defaults(func=_build)
    a = c.add_parser("augment", help="write the data-augmented training set (reproducible by seed)")
    a.add_argument("--corpus", default=None)
    a.add_argument("--out", required=True)
    a.add_argument("--per-entry", type=int, default=8)
    a.add_argument("--seed", type=int, default=0)
    a.add_argument("--force", action="store_true", help=FORCE_HELP)
    a.set_defaults(func=_augment)
    h = c.add_parser("import-h2sl", help="read h2sl XML instructions (adcg branch format) into a corpus")
    h.add_argument("dir")
    h.add_argument("--out", required=True)
    h.add_argument("--force", action="store_true", help=FORCE_HELP)
    h.set_defaults(func=_import_h2sl)
    x = c.add_parser("export-h2sl", help="write a corpus (generic symbols layer) as h2sl XML")
    x.add_argument("dir")
    x.add_argument("--out", required=True)
    x.add_argument("--force", action="store_true", help=FORCE_HELP)
    x.set_defaults(func=_export_h2sl)
    from ..annotate.cli import register_corpus_agreement  # the agreement figures live with the annotation tool

    register_corpus_agreement(c)


def _parse(args) -> int:
    from .models import DEFAULT_DIR
    from .parser import Parser

    parser = Parser.load(Path(args.models or DEFAULT_DIR) / "parser.json")
    r = parser.parse(args.text)
    if args.json:
        print(json.dumps({"text": args.text, "parse": r.tree.bracketed(), "warnings": list(r.warnings)}))
    else:
        for w in r.warnings:
            print(f"warning: {w}", file=sys.stderr)
        print(r.tree.bracketed())
    return 0


def _load_base(path):
    from .corpus import load_corpus

    return load_corpus(path)


def _train(args) -> int:
    from .models import DEFAULT_DIR
    from .train import DEFAULT_PER_ENTRY, train_all

    base = _load_base(args.corpus)
    out = Path(args.out or DEFAULT_DIR)
    rep = train_all(base, out, per_entry=DEFAULT_PER_ENTRY if args.augment is None else args.augment, seed=args.seed, quiet=args.quiet)
    if args.json:
        print(json.dumps(rep))
        return 0
    print(f"trained on {len(base)} instructions ({rep['training_entries']} with augmentation), corpus version {rep['corpus_version']}")
    for name, info in rep["models"].items():
        print(f"  {name:<11} {info['train_seconds']:6.1f} s  {info['iterations']:4d} L-BFGS iterations  {info['examples']} examples")
    print(f"  total       {rep['train_seconds_total']:6.1f} s -> {out}")
    return 0


def _eval(args) -> int:
    from .train import DEFAULT_PER_ENTRY, cross_validate

    base = _load_base(args.corpus)
    per_entry = DEFAULT_PER_ENTRY if args.augment is None else args.augment
    r = cross_validate(base, folds=args.folds, per_entry=per_entry, seed=args.seed, quiet=args.quiet or args.json,
                       beam=args.beam)
    if args.json:
        print(json.dumps(r))
        return 0
    print(f"{r['folds']}-fold cross-validation, folds grouped by base instruction ({r['seconds']:.0f} s)")
    print(f"  {'model':<11} {'root':>7} {'complete':>9} {'held out':>9}")
    for name, m in r["models"].items():
        print(f"  {name:<11} {m['root_accuracy']:7.1%} {m['complete_accuracy']:9.1%} {m['held_out']:9d}")
    if r["parser_exact_match"] is not None:
        print(f"  parser exact tree match {r['parser_exact_match']:.1%}")
    return 0


def _world(args):
    if not (args.world or args.world_file):
        return None
    from ..sim.world import load_world
    from .corpus import WORLDS_DIR

    if args.world_file:
        return load_world(args.world_file)
    p = WORLDS_DIR / f"{args.world}.yaml"
    return load_world(p if p.is_file() else args.world)


def _infer(args) -> int:
    from .grounder import Grounder

    grounder = Grounder.load(args.models)
    g = grounder.ground(args.text, args.tree)
    spec = _world(args)
    out = {
        "text": g.text, "parse": g.parse,
        "perception": {"detectors": list(g.detectors), "probability": round(g.detector_probability, 6)},
        "annotations": [a.to_json() for a in g.annotations],
        "annotation_probability": round(g.annotation_probability, 6),
        "warnings": list(g.warnings),
    }
    if spec is not None:
        bs = grounder.behaviors(g, spec.to_hypothesis())
        if bs:
            best = bs[0]
            out["behavior"] = {"type": best.type, "target": best.target, "probability": round(best.probability, 6), "target_class": best.target_class}
            out["alternatives"] = [{"type": b.type, "target": b.target, "probability": round(b.probability, 6)} for b in bs[1 : 1 + args.top]]
            out["world"] = spec.name
    if args.json:
        print(json.dumps(out))
        return 0
    for w in g.warnings:
        print(f"warning: {w}", file=sys.stderr)
    print(f"parse:       {g.parse}")
    print(f"detectors:   {', '.join(g.detectors) or '-'}  (p = {g.detector_probability:.3f})")
    print(f"annotations: {', '.join(str(a) for a in g.annotations) or '-'}  (p = {g.annotation_probability:.3f})")
    if "behavior" in out:
        b = out["behavior"]
        print(f"behavior:    {b['type']}({b['target']})  (p = {b['probability']:.3f}) in world {spec.name}")
        for a in out["alternatives"]:
            print(f"             {a['type']}({a['target']})  (p = {a['probability']:.3f})")
    return 0


def _validate(args) -> int:
    from .validate import validate_corpus

    rep = validate_corpus(args.path)
    if args.json:
        print(json.dumps(rep))
    else:
        for e in rep["errors"]:
            print(e)
        print(f"{rep['files']} files, {len(rep['errors'])} errors; {rep['summary']}")
    return 0 if not rep["errors"] else 1


FORCE_HELP = ("replace files in --out of the names it writes that no aptk corpus command wrote there "
              "and that hold something else (without it they are refused, before anything is written)")
BUILD_MANIFEST = ".aptk-build-manifest"  # no .json suffix: the corpus loaders read *.json


def _build(args) -> int:
    from ..atomic import write_json_atomic
    from .build import read_source
    from .corpus import BASE_DIR, CORPUS_DIR, save_corpus

    src = Path(args.source) if args.source else CORPUS_DIR / "source" / "base.txt"
    entries = read_source(src)
    out = Path(args.out) if args.out else BASE_DIR
    # only files an earlier build wrote (listed in its manifest) are removed when their entry is gone;
    # other *.json files in the folder are a user's and stay
    manifest = out / BUILD_MANIFEST
    try:
        before = set(json.loads(manifest.read_text(encoding="utf-8")).get("files", [])) if manifest.is_file() else set()
    except (ValueError, AttributeError):
        before = set()
    n = save_corpus(entries, out, command="aptk corpus build", force=args.force, owned=before)
    now = {f"{e.id}.json" for e in entries}
    stale = sorted(f for f in before - now if (out / f).is_file() and "/" not in f)
    for f in stale:
        (out / f).unlink()
    write_json_atomic(manifest, {"source": str(src), "files": sorted(now)})
    print(f"wrote {n} corpus files to {out}" + (f" (removed {len(stale)} this build wrote before)" if stale else ""))
    return 0


def _augment(args) -> int:
    from .augment import augment
    from .corpus import save_corpus

    base = _load_base(args.corpus)
    data = augment(base, per_entry=args.per_entry, seed=args.seed)
    n = save_corpus(data, args.out, command="aptk corpus augment", force=args.force)
    print(f"wrote {n} entries ({len(base)} base + {n - len(base)} variants, seed {args.seed}) to {args.out}")
    return 0


def _import_h2sl(args) -> int:
    from .corpus import save_corpus
    from .h2sl import import_dir

    entries = import_dir(args.dir)
    n = save_corpus(entries, args.out, command="aptk corpus import-h2sl", force=args.force)
    print(f"imported {n} h2sl instructions from {args.dir} into {args.out}")
    return 0


def _export_h2sl(args) -> int:
    from .h2sl import export_dir

    n = export_dir(_load_base(args.dir), args.out, force=args.force)
    print(f"exported {n} instructions as h2sl XML to {args.out}")
    return 0
