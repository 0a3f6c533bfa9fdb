"""The generic space's features written candidate by candidate, straight from their definitions: the
reference the table-driven, sparse construction in toolkit.nlu.generic must equal."""

from __future__ import annotations

import numpy as np

from toolkit.nlu.generic import MAX_RANK, MAX_SIZE, ordered


def _ends(g, pos) -> list[tuple[str, str]]:
    """(object, place) of a group's first, last and middle member along x and y."""
    out = []
    for ax, name in ((0, "x"), (1, "y")):
        order = sorted((i for i in g if i in pos), key=lambda i: (pos[i][ax], i))
        if not order:
            continue
        out += [(order[0], f"{name}_min"), (order[-1], f"{name}_max")]
        if len(order) % 2 == 1:
            out.append((order[len(order) // 2], f"{name}_mid"))
    return out


def features(space, s, phrase, children, ctx) -> set[str]:
    child = set().union(*(set(g) for _p, g in children)) if children else set()
    args = {a for c in child for a in c[1:]}
    objs = {c[1] for c in child if c[0] == "object"}
    said = {a for a in args if a in space._place_words}
    groups = [frozenset(a.split("+")) for a in args if "+" in a]
    sizes = {int(a) for a in args if a.isdigit()}
    own = {w.text for w in phrase.words}
    below = {w.text for w in phrase.leaves()}
    k = s[0]
    fs = {"bias", f"kind={k}"}
    if s in child:
        fs |= {"in_child", f"{k}:in_child"}
    held = set(s[1:])
    for a, r in zip(s[1:], space.kinds[k]):
        if r == "objs":
            held |= set(a.split("+"))
    fs |= {f"{k}:contains:{c[0]}" for c in child if c[0] in space.kinds and set(c[1:]) <= held}

    def word(pre: str, v: str, own_name: str = "type_word", yield_name: str = "type_in_yield") -> None:
        """The word naming a value or a type: the phrase's own, or one further down its yield."""
        if v in below:
            fs.add(f"{pre}:{own_name}" if v in own else f"{pre}:{yield_name}")

    for i, (a, r) in enumerate(zip(s[1:], space.kinds[k])):
        pre = f"{k}:{i}"
        if r == "obj":
            t = ctx.type.get(a, "")
            fs |= {f"{pre}:type={t}", f"{pre}:rank={min(ctx.rank.get(a, MAX_RANK), MAX_RANK)}",
                   f"{pre}:rrank={min(ctx.rrank.get(a, MAX_RANK), MAX_RANK)}"}
            if ctx.count.get(t, 0) == 1:
                fs.add(f"{pre}:unique_type")
            fs |= {f"{pre}:place={q}" for q in ctx.place.get(a, ())}
            fs |= {f"{pre}:place={q}:with={v}" for q in ctx.place.get(a, ()) for v in said}
            if a in objs:
                fs.add(f"{pre}:child_object")
            if a in args:
                fs.add(f"{pre}:in_child_symbol")
            word(pre, t)
            for g in groups:
                if a in g:
                    fs.add(f"{pre}:member_of_child_group")
                    for oid, q in _ends(g, ctx.pos):
                        if oid == a:
                            fs.add(f"{pre}:in_child_group={q}")
                            fs |= {f"{pre}:in_child_group={q}:with={v}" for v in said}
            for g, (_t, _arr, size) in ctx.groups.items():
                if size in sizes and a in g.split("+"):
                    fs.add(f"{pre}:in_sized_group")
                    for q in ctx.group_place.get(g, ()):
                        fs.add(f"{pre}:in_sized_group={q}")
                        fs |= {f"{pre}:in_sized_group={q}:with={v}" for v in said}
            if sizes and a in ctx.nth:
                nth = {f"nth_of_type={d}" for d, n in ctx.nth[a].items() if n in sizes}
                if ctx.rank.get(a) in sizes:
                    nth.add("nth_near")
                if ctx.rrank.get(a) in sizes:
                    nth.add("nth_far")
                for g in groups:
                    for d, order in ordered([i for i in g if i in ctx.pos], ctx.pos).items():
                        if a in order and order.index(a) + 1 in sizes:
                            nth.add(f"nth_in_group={d}")
                fs |= {f"{pre}:{n}" for n in nth} | {f"{pre}:{n}:with={v}" for n in nth for v in said}
        elif r == "objs":
            ids = a.split("+")
            t, arranged, size = ctx.group(a)
            fs |= {f"{pre}:type={t}", f"{pre}:size={min(size, MAX_SIZE)}", f"{pre}:arranged={arranged}"}
            fs |= {f"{pre}:place={q}" for q in ctx.group_place.get(a, ())}
            fs |= {f"{pre}:place={q}:with={v}" for q in ctx.group_place.get(a, ()) for v in said}
            if str(size) in args:
                fs.add(f"{pre}:size_is_child_value")
            if objs and set(ids) == objs:
                fs.add(f"{pre}:child_objects")
            if set(ids) & objs:
                fs.add(f"{pre}:has_child_object")
            if any(set(ids) < g for g in groups):
                fs.add(f"{pre}:within_child_group")
            if a in args:
                fs.add(f"{pre}:in_child_symbol")
            word(pre, t)
        else:
            fs.add(f"{pre}={a}")
            if a in args:
                fs |= {f"{pre}:val_in_child", f"{pre}={a}:in_child"}
            word(pre, a, "val_word", "val_in_yield")
    return fs


def dense_rows(space, cands, phrase, children, ctx) -> np.ndarray:
    """One row per candidate: its features (those of the space's vocabulary) as 0/1."""
    U = np.zeros((len(cands), len(space.names)))
    for r, s in enumerate(cands):
        U[r, [space.col[f] for f in features(space, s, phrase, children, ctx) if f in space.col]] = 1
    return U
