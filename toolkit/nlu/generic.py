"""The generic symbol mode: a DCG over whatever symbol kinds a corpus uses (e.g. one imported from h2sl),
beside our three fixed models. The kinds, which arguments name world objects and the values the others
take are learned from the corpus; candidates are every well-typed symbol over a phrase's world, and
features are generic: kind and argument values, object types, matches with the children's groundings
(the same symbol, a child symbol it contains, its objects), word matches and distance ranks."""

from __future__ import annotations

import itertools
from typing import Sequence

import numpy as np

from .corpus import Entry
from .symbols import Symbol
from .tree import Phrase

MAX_RANK = 4


class GenericContext:
    def __init__(self, objects: Sequence[dict]) -> None:
        self.ids = [str(o["id"]) for o in objects]
        self.type = {str(o["id"]): str(o.get("type", "")) for o in objects}
        pos = {str(o["id"]): np.asarray(o.get("position", (0.0, 0.0, 0.0)), float)[:3] for o in objects}
        robots = [i for i in self.ids if self.type[i] == "robot"]
        origin = pos[robots[0]] if robots else np.zeros(3)
        d = {i: float(np.linalg.norm(pos[i] - origin)) for i in self.ids}
        self.rank: dict[str, int] = {}
        self.rrank: dict[str, int] = {}
        for t in set(self.type.values()):
            same = sorted((i for i in self.ids if self.type[i] == t), key=lambda i: (d[i], i))
            for k, i in enumerate(same):
                self.rank[i] = k + 1
                self.rrank[i] = len(same) - k
        self.count = {t: sum(1 for i in self.ids if self.type[i] == t) for t in set(self.type.values())}
        self.types = sorted(t for t in set(self.type.values()) if t != "robot")
        self.prepared: dict = {}


class GenericSpace:
    name = "symbols"

    def __init__(self, meta: dict | None = None) -> None:
        g = (meta or {}).get("generic") or {}
        self.kinds: dict[str, list] = {k: [tuple(r) if isinstance(r, list) else r for r in v] for k, v in g.get("kinds", {}).items()}
        self.names: list[str] = list(g.get("features", []))
        self.col = {f: i for i, f in enumerate(self.names)}
        self.frozen = bool(self.names)

    # roles: "obj" (an object id of the world), "type" (an object type) or ("cat", [values])
    def learn(self, entries: Sequence[Entry]) -> None:
        values: dict[str, list[set]] = {}
        is_obj: dict[str, list[bool]] = {}
        for e in entries:
            ids = {str(o["id"]) for o in e.context.objects}
            for g in e.groundings.values():
                for s in g.get("symbols", ()):
                    vs = values.setdefault(s[0], [set() for _ in s[1:]])
                    ob = is_obj.setdefault(s[0], [True] * (len(s) - 1))
                    for i, a in enumerate(s[1:]):
                        vs[i].add(a)
                        ob[i] = ob[i] and a in ids
        types = {str(o.get("type", "")) for e in entries for o in e.context.objects}
        # categorical roles that share values share one domain (a spatial relation seen only as a
        # constraint's reference relation is still a candidate region); roles over object types take
        # the types of the phrase's world
        roles = [(k, i) for k, vs in values.items() for i in range(len(vs)) if not is_obj[k][i]]
        comp = {r: {r} for r in roles}
        for a_ in roles:
            for b_ in roles:
                if a_ < b_ and values[a_[0]][a_[1]] & values[b_[0]][b_[1]] and comp[a_] is not comp[b_]:
                    merged = comp[a_] | comp[b_]
                    for r in merged:
                        comp[r] = merged
        self.kinds = {}
        for k, vs in values.items():
            rs: list = []
            for i in range(len(vs)):
                if is_obj[k][i]:
                    rs.append("obj")
                elif vs[i] <= types:
                    rs.append("type")
                else:
                    rs.append(("cat", sorted(set().union(*(values[kk][ii] for kk, ii in comp[(k, i)])))))
            self.kinds[k] = rs
        self.names = self._feature_vocabulary(sorted(types))
        self.col = {f: i for i, f in enumerate(self.names)}
        self.frozen = True

    def _feature_vocabulary(self, types: list[str]) -> list[str]:
        names = ["bias", "in_child"]
        for k, roles in sorted(self.kinds.items()):
            names += [f"kind={k}", f"{k}:in_child"] + [f"{k}:contains:{k2}" for k2 in sorted(self.kinds)]
            for i, r in enumerate(roles):
                if r == "obj":
                    names += [f"{k}:{i}:type={t}" for t in types]
                    names += [f"{k}:{i}:{x}" for x in ("child_object", "in_child_symbol", "type_word", "type_in_yield", "unique_type")]
                    names += [f"{k}:{i}:rank={q}" for q in range(1, MAX_RANK + 1)] + [f"{k}:{i}:rrank={q}" for q in range(1, MAX_RANK + 1)]
                else:
                    vals = types if r == "type" else r[1]
                    names += [f"{k}:{i}={v}" for v in vals] + [f"{k}:{i}={v}:in_child" for v in vals]
                    names += [f"{k}:{i}:{x}" for x in ("val_in_child", "val_word", "val_in_yield")]
        return names

    def meta(self) -> dict:
        return {"generic": {"kinds": {k: [list(r) if isinstance(r, tuple) else r for r in v] for k, v in self.kinds.items()}, "features": self.names}}

    def feature_names(self) -> list[str]:
        return self.names

    def context(self, e: Entry) -> GenericContext:
        return GenericContext(e.context.objects)

    def _symbols(self, ctx: GenericContext) -> list[Symbol]:
        out: list[Symbol] = []
        for k, roles in self.kinds.items():
            doms = [ctx.ids if r == "obj" else (ctx.types if r == "type" else r[1]) for r in roles]
            out.extend((k, *args) for args in itertools.product(*doms))
        return out

    def _prepare(self, ctx: GenericContext) -> dict:
        """Everything about a world's candidates that does not depend on the phrase: computed once."""
        prep = ctx.prepared.get(id(self))
        if prep is not None:
            return prep
        col = self.col
        cands = self._symbols(ctx)
        n, S = len(cands), len(self.names)
        U0 = np.zeros((n, S), dtype=np.float32)
        by_value: dict[str, list] = {}  # value -> [(cand, col_a, col_b)] for "names a child's object/value"
        by_word: dict[str, list] = {}  # word -> [(cand, col_word, col_yield)]
        by_arg: dict[str, list] = {}  # value -> cands having it among their arguments
        child_object: dict[str, list] = {}
        kind_in_child = np.zeros(n, dtype=np.int64)
        contains_col = {k2: np.zeros(n, dtype=np.int64) for k2 in self.kinds}
        for ci, s in enumerate(cands):
            k = s[0]
            fs = ["bias", f"kind={k}"]
            for i, (a, r) in enumerate(zip(s[1:], self.kinds[k])):
                if r == "obj":
                    t = ctx.type.get(a, "")
                    fs += [f"{k}:{i}:type={t}", f"{k}:{i}:rank={min(ctx.rank.get(a, MAX_RANK), MAX_RANK)}",
                           f"{k}:{i}:rrank={min(ctx.rrank.get(a, MAX_RANK), MAX_RANK)}"]
                    if ctx.count.get(t, 0) == 1:
                        fs.append(f"{k}:{i}:unique_type")
                    child_object.setdefault(a, []).append((ci, col[f"{k}:{i}:child_object"]))
                    by_value.setdefault(a, []).append((ci, col[f"{k}:{i}:in_child_symbol"], -1))
                    by_word.setdefault(t, []).append((ci, col[f"{k}:{i}:type_word"], col[f"{k}:{i}:type_in_yield"]))
                else:
                    fs.append(f"{k}:{i}={a}")
                    by_value.setdefault(a, []).append((ci, col[f"{k}:{i}:val_in_child"], col.get(f"{k}:{i}={a}:in_child", -1)))
                    by_word.setdefault(a, []).append((ci, col[f"{k}:{i}:val_word"], col[f"{k}:{i}:val_in_yield"]))
            for a in set(s[1:]):
                by_arg.setdefault(a, []).append(ci)
            U0[ci, [col[f] for f in fs if f in col]] = 1
            kind_in_child[ci] = col[f"{k}:in_child"]
            for k2 in self.kinds:
                contains_col[k2][ci] = col[f"{k}:contains:{k2}"]

        def arr(d):
            return {key: np.array(v, dtype=np.int64).reshape(-1, 3 if v and len(v[0]) == 3 else 2) for key, v in d.items()}

        prep = {
            "cands": cands, "index": {s: i for i, s in enumerate(cands)}, "U0": U0,
            "by_value": arr(by_value), "by_word": arr(by_word), "child_object": arr(child_object),
            "by_arg": {a: set(v) for a, v in by_arg.items()}, "kind_in_child": kind_in_child,
            "contains_col": contains_col, "all": set(range(n)), "in_child": col["in_child"],
        }
        ctx.prepared[id(self)] = prep
        return prep

    def candidates(self, phrase: Phrase, children, ctx: GenericContext):
        prep = self._prepare(ctx)
        U = prep["U0"].copy()
        child: set = set()
        for _p, g in children:
            child |= set(g)
        index = prep["index"]
        hit = [index[s] for s in child if s in index]
        if hit:
            h = np.array(hit)
            U[h, prep["in_child"]] = 1
            U[h, prep["kind_in_child"][h]] = 1
        by_arg = prep["by_arg"]
        for c in child:
            args = set(c[1:])
            if c[0] not in prep["contains_col"]:
                continue
            sets = [by_arg.get(a, set()) for a in args]
            inside = set.intersection(*sets) if sets else prep["all"]
            if inside:
                h = np.fromiter(inside, dtype=np.int64)
                U[h, prep["contains_col"][c[0]][h]] = 1
        child_args = {a for s in child for a in s[1:]}
        for a in {s[1] for s in child if s[0] == "object"}:
            m = prep["child_object"].get(a)
            if m is not None:
                U[m[:, 0], m[:, 1]] = 1
        for a in child_args:
            m = prep["by_value"].get(a)
            if m is not None:
                U[m[:, 0], m[:, 1]] = 1
                ok = m[:, 2] >= 0
                U[m[ok, 0], m[ok, 2]] = 1
        words = {w.text for w in phrase.words}
        for w in {w.text for w in phrase.leaves()}:
            m = prep["by_word"].get(w)
            if m is not None:
                U[m[:, 0], m[:, 1] if w in words else m[:, 2]] = 1
        return prep["cands"], U
