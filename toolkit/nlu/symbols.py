"""Grounding symbols as hashable tuples, written in corpus files as short strings.

Perception: a class name (``ball``). Annotation: ``exists(ball)``, a relation ``inside(ball,box)``, and on
prepositional phrases ``region(inside,box)``. Behavior: ``object(ball_1)``, ``region(inside,box_2)`` and the
root behavior ``retrieve(ball_1)`` (type navigate, retrieve or pickup). Generic (h2sl) symbols are
``kind(arg,...)`` with whatever arguments the source format has.
"""

from __future__ import annotations

import re

Symbol = tuple[str, ...]

_SYM = re.compile(r"^([A-Za-z_][\w\-]*)(?:\(([^()]*)\))?$")


def parse_symbol(s: str) -> Symbol:
    """``"inside(ball,box)"`` -> ``("inside", "ball", "box")``; ``"ball"`` -> ``("ball",)``."""
    m = _SYM.match(s.strip())
    if not m:
        raise ValueError(f"not a symbol: {s!r} (expected name or name(arg,...))")
    args = [a.strip() for a in m.group(2).split(",")] if m.group(2) is not None else []
    if any(not a for a in args):
        raise ValueError(f"empty argument in symbol {s!r}")
    return (m.group(1), *args)


def format_symbol(sym: Symbol) -> str:
    if len(sym) == 1:
        return sym[0]
    return f"{sym[0]}({','.join(sym[1:])})"


def sort_symbols(syms) -> list[str]:
    return sorted(format_symbol(s) if isinstance(s, tuple) else s for s in syms)
