"""The one command-line entry point, ``aptk``. Each area registers its own subcommands.

Every area has a ``toolkit/<area>/cli.py`` with ``register(subparsers)``; handlers import their heavy
dependencies lazily so ``aptk --help`` stays fast. Errors a user can cause are ``AptkError``s: printed
as one message, exit code 2, no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .atomic import output_oserror
from .errors import AptkError

# (module with register(), ...) in the order ``aptk --help`` lists them.
AREAS = (
    "toolkit.sim.cli",
    "toolkit.ingest.cli",
    "toolkit.dataset.cli",
    "toolkit.nlu.cli",
    "toolkit.perception.cli",
    "toolkit.mapping.cli",
    "toolkit.replay.cli",
    "toolkit.live.cli",
    "toolkit.annotate.cli",
    "toolkit.sweep.cli",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="aptk",
        description="Adaptive-perception toolkit: simulate, ingest, ground language, perceive, map and replay.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in AREAS:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name and (name == e.name or name.startswith(e.name + ".")):  # area not built yet
                continue
            raise
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0 if args.command is None else 2
    try:
        rc = args.func(args)
    except AptkError as e:
        print(f"aptk: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print("aptk: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as e:  # the file system refused a write (full disk, read-only, a folder in the way)
        err = output_oserror(e)
        if err is None:
            raise
        print(f"aptk: error: {err}", file=sys.stderr)
        return err.exit_code
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
