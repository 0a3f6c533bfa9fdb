"""``aptk annotate (serve|user|queue|retrain|export|import)`` and the ``aptk corpus agreement`` handler.
Heavy imports happen inside the handlers."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    a = sub.add_parser("annotate", help="the corpus annotation tool: web app, users, queue, retraining, export")
    a = a.add_subparsers(dest="annotate_cmd", metavar="COMMAND")

    s = a.add_parser("serve", help="start the annotation web app")
    s.add_argument("--corpus", default=None, help="corpus folder (default corpus/)")
    s.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1; others need users with tokens)")
    s.add_argument("--port", type=int, default=8765)
    s.add_argument("--models", default=None, help="model folder the proposals come from and retraining writes (default models/nlu)")
    s.add_argument("--double-share", type=float, default=0.10, help="share of typed-in items given to two annotators (default 0.10)")
    s.set_defaults(func=_serve)

    u = a.add_parser("user", help="manage annotators").add_subparsers(dest="user_cmd", metavar="COMMAND")
    ua = u.add_parser("add", help="add a user and print their token once (only its hash is stored)")
    ua.add_argument("name")
    ua.add_argument("--role", default="annotator", choices=("annotator", "reviewer"))
    ua.add_argument("--corpus", default=None)
    ua.add_argument("--force", action="store_true", help="replace an existing user's token")
    ua.set_defaults(func=_user_add)
    ul = u.add_parser("list", help="list users and roles")
    ul.add_argument("--corpus", default=None)
    ul.set_defaults(func=_user_list)

    q = a.add_parser("queue", help="the work queue").add_subparsers(dest="queue_cmd", metavar="COMMAND")
    qa = q.add_parser("add", help="queue instructions from text files (one a line) or the /instruction messages of datasets")
    qa.add_argument("sources", nargs="+", metavar="FILE|DATASET")
    w = qa.add_mutually_exclusive_group()
    w.add_argument("--world", default=None, help="context world for items without one (a corpus world; default the first)")
    w.add_argument("--world-file", default=None, help="a world spec file as the context of items without one")
    qa.add_argument("--double-share", type=float, default=0.10, help="share of items given to two annotators (default 0.10)")
    qa.add_argument("--corpus", default=None)
    qa.add_argument("--models", default=None)
    qa.set_defaults(func=_queue_add)
    ql = q.add_parser("list", help="open items, most uncertain first")
    ql.add_argument("--corpus", default=None)
    ql.add_argument("--limit", type=int, default=20)
    ql.add_argument("--json", action="store_true")
    ql.set_defaults(func=_queue_list)

    r = a.add_parser("retrain", help="retrain the language models on base + approved examples (runs `aptk nlu train`)")
    r.add_argument("--corpus", default=None)
    r.add_argument("--models", default=None, help="model folder to replace (default models/nlu)")
    r.add_argument("--folds", type=int, default=3, help="cross-validation folds for the before/after figures")
    r.add_argument("--no-eval", action="store_true", help="train only, no cross-validation")
    r.add_argument("--include-submitted", action="store_true", help="train on submitted (not yet approved) examples too")
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=_retrain)

    e = a.add_parser("export", help="export the approved corpus as JSONL or h2sl XML")
    e.add_argument("--format", choices=("jsonl", "h2sl"), default="jsonl")
    e.add_argument("--out", required=True, help="a .jsonl file, or a folder for h2sl")
    e.add_argument("--include-base", action="store_true", help="the base examples too")
    e.add_argument("--force", action="store_true", help="replace an existing output file")
    e.add_argument("--corpus", default=None)
    e.set_defaults(func=_export)

    i = a.add_parser("import", help="import a JSONL file or an h2sl folder written by export into corpus/annotated")
    i.add_argument("source")
    i.add_argument("--force", action="store_true", help="replace examples of the same id")
    i.add_argument("--corpus", default=None)
    i.set_defaults(func=_import)


def register_corpus_agreement(corpus_sub: argparse._SubParsersAction) -> None:
    """Called by toolkit/nlu/cli.py to add ``aptk corpus agreement`` to its command group."""
    g = corpus_sub.add_parser("agreement", help="inter-annotator agreement per layer (exact match, Cohen's kappa)")
    g.add_argument("--corpus", default=None, help="corpus folder (default corpus/)")
    g.add_argument("--json", action="store_true")
    g.set_defaults(func=_agreement)


def _ws(args):
    from .store import Workspace

    return Workspace.open(args.corpus)


def _serve(args) -> int:
    from .server import check_bind, serve
    from .users import has_users

    ws = _ws(args)
    check_bind(ws, args.host)  # before announcing an address it would refuse
    if not has_users(ws):
        print("note: no users yet; add one with `aptk annotate user add NAME` to sign in", file=sys.stderr)
    print(f"aptk annotate: http://{args.host}:{args.port}/  (corpus {ws.root})", file=sys.stderr)
    serve(ws, host=args.host, port=args.port, model_dir=Path(args.models) if args.models else None, double_share=args.double_share)
    return 0


def _user_add(args) -> int:
    from .users import add_user

    token = add_user(_ws(args), args.name, args.role, force=args.force)
    print(f"user {args.name} ({args.role}); token (shown once, only its hash is stored):")
    print(token)
    return 0


def _user_list(args) -> int:
    from .users import list_users

    for u in list_users(_ws(args)):
        print(f"{u.name:<20} {u.role}")
    return 0


def _queue_add(args) -> int:
    from ..nlu.grounder import Grounder
    from .propose import corpus_worlds, score
    from .queue import add_items, read_sources
    from .store import AnnotateError

    ws = _ws(args)
    world = args.world or (corpus_worlds()[0] if corpus_worlds() else None)
    if args.world and args.world not in corpus_worlds():
        raise AnnotateError(f"--world {args.world!r}: not a corpus world; worlds are {', '.join(corpus_worlds())}")
    default = {"world": world} if world else None
    if args.world_file:
        from ..sim.world import load_world
        from .queue import context_from_spec

        default = context_from_spec(load_world(Path(args.world_file)))
    items = read_sources(args.sources)
    g = Grounder.load(args.models)
    new = add_items(ws, items, default_context=default, double_share=args.double_share,
                    scorer=lambda t, c: score(g, t, c))
    doubles = sum(i["double"] for i in new)
    print(f"queued {len(new)} instructions ({doubles} for two annotators) in {ws.meta / 'queue.json'}")
    return 0


def _queue_list(args) -> int:
    from .queue import open_items

    items = open_items(_ws(args), limit=args.limit)
    if args.json:
        print(json.dumps(items))
        return 0
    for i in items:
        ctx = (i.get("context") or {}).get("world", "inline world")
        print(f"{i['id']}  {i['uncertainty']:.3f}  {'2x' if i['double'] else '  '}  {ctx:<8} {i['text']}")
    return 0


def _retrain(args) -> int:
    from ..nlu.models import DEFAULT_DIR
    from .retrain import Retrainer
    from .store import AnnotateError, Index

    ws = _ws(args)
    rt = Retrainer(ws, Index(ws), Path(args.models) if args.models else DEFAULT_DIR)
    st = rt.run(folds=args.folds, evaluate=not args.no_eval, include_submitted=args.include_submitted)
    if args.json:
        print(json.dumps(st))
    if st["state"] != "done":
        raise AnnotateError(f"retraining failed; the previous models stay in use: {st['error']}")
    if not args.json:
        print(f"retrained on {st['examples']} examples (training set {st['corpus_version']}) -> {st['model_dir']}")
        for key in ("before", "after"):
            if st.get(key):
                figs = ", ".join(f"{n} {m['root_accuracy']:.1%}" for n, m in st[key]["models"].items())
                print(f"  {key:<6} cross-validated root accuracy: {figs}")
    return 0


def _export(args) -> int:
    from ..atomic import write_bytes_atomic
    from .exchange import export_h2sl, export_jsonl
    from .store import AnnotateError, Index

    ws = _ws(args)
    out = Path(args.out)
    if args.format == "jsonl":
        if out.exists() and not args.force:
            raise AnnotateError(f"{out} exists; pass --force to replace it")
        data = export_jsonl(Index(ws), include_base=args.include_base)
        write_bytes_atomic(out, data)
        n = data.count(b"\n")
        print(f"exported {n} examples to {out}")
    else:
        if out.exists() and any(out.iterdir()) and not args.force:
            raise AnnotateError(f"{out} is not empty; pass --force to write into it")
        n = export_h2sl(Index(ws), out, include_base=args.include_base)
        print(f"exported {n} examples as h2sl XML to {out}")
    return 0


def _import(args) -> int:
    from .exchange import import_h2sl, import_jsonl

    ws = _ws(args)
    src = Path(args.source)
    n = import_h2sl(ws, src, force=args.force) if src.is_dir() else import_jsonl(ws, src, force=args.force)
    print(f"imported {n} examples into {ws.annotated}")
    return 0


def _agreement(args) -> int:
    from .agreement import agreement

    rep = agreement(_ws(args))
    if args.json:
        print(json.dumps(rep))
        return 0
    print(f"{rep['pairs']} doubly annotated examples")
    print(f"  {'layer':<11} {'exact':>7} {'kappa':>7} {'decisions':>10}")
    for layer, m in rep["layers"].items():
        ex = f"{m['exact_match']:.1%}" if m["exact_match"] is not None else "-"
        k = f"{m['kappa']:.3f}" if m["kappa"] is not None else "-"
        print(f"  {layer:<11} {ex:>7} {k:>7} {m['decisions']:>10}")
    return 0
