"""The generic symbol mode: a DCG over whatever symbol kinds a corpus uses (e.g. one imported from h2sl),
beside our three fixed models. The kinds, which arguments name world objects and the values the others
take are learned from the corpus; candidates are every well-typed symbol over a phrase's world, and
features are generic: kind and argument values, object types, matches with the children's groundings
(the same symbol, a child symbol it contains, its objects), word matches and distance ranks.

An argument may also be a set of objects (h2sl's containers: ``container(row,o3+o6+o7)``); its candidates
are groups the world suggests -- all objects of a type, and runs of them along x or along y -- with
features for their type, size and arrangement. Kinds whose candidates over the whole world would be too
many (``region_container``: every relation around every group) are composed per phrase from the values
its children ground to (a small categorical domain in full where no child names one of its values)."""

from __future__ import annotations

import itertools
from typing import Sequence

import numpy as np

from .corpus import Entry
from .symbols import Symbol
from .tree import Phrase

MAX_RANK = 4
MAX_SIZE = 12
PLACES = ("x_min", "x_max", "x_mid", "y_min", "y_max", "y_mid")  # group sizes above this share one feature
WORLD_CAP = 400  # a kind with more candidates over a whole world is composed from the children
SMALL_CAT = 24  # a categorical domain this small is enumerated in full when composing
NOT_APPLICABLE = {"na"}  # h2sl's "not applicable" value: shared by unrelated roles, so no evidence of one domain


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
        self.pos = pos
        # where an object or a group lies among its kind along x and y: first, last or between
        self.place: dict[str, list[str]] = {}
        for t in set(self.type.values()):
            same = [i for i in self.ids if self.type[i] == t]
            if len(same) > 1:
                for ax, name in ((0, "x"), (1, "y")):
                    order = sorted(same, key=lambda i: (pos[i][ax], i))
                    self.place.setdefault(order[0], []).append(f"{name}_min")
                    self.place.setdefault(order[-1], []).append(f"{name}_max")
                    if len(order) % 2 == 1 and len(order) > 2:
                        self.place.setdefault(order[len(order) // 2], []).append(f"{name}_mid")
        self.count = {t: sum(1 for i in self.ids if self.type[i] == t) for t in set(self.type.values())}
        self.types = sorted(t for t in set(self.type.values()) if t != "robot")
        self.prepared: dict = {}
        # groups of objects the world suggests: every type's objects, and runs of them along x or y
        self.groups: dict[str, tuple[str, str, int]] = {}  # "a+b+c" -> (type, arrangement, size)
        for t in sorted(set(self.type.values())):
            same = [i for i in self.ids if self.type[i] == t]
            if len(same) < 2:
                continue
            self.groups.setdefault("+".join(sorted(same)), (t, "all", len(same)))
            for ax, name in ((0, "x"), (1, "y")):
                order = sorted(same, key=lambda i: (pos[i][ax], i))
                for a in range(len(order)):
                    for b in range(a + 2, len(order) + 1):
                        if b - a < len(order):
                            self.groups.setdefault("+".join(sorted(order[a:b])), (t, name, b - a))
        # a group's place among the groups of its type and size (the row on the right, the left column)
        self.group_place: dict[str, list[str]] = {}
        by_kind: dict[tuple, list[str]] = {}
        for g, (t, _arr, size) in self.groups.items():
            by_kind.setdefault((t, size), []).append(g)
        for gs in by_kind.values():
            if len(gs) < 2:
                continue
            centre = {g: np.mean([pos[i] for i in g.split("+")], axis=0) for g in gs}
            for ax, name in ((0, "x"), (1, "y")):
                order = sorted(gs, key=lambda g: (centre[g][ax], g))
                self.group_place.setdefault(order[0], []).append(f"{name}_min")
                self.group_place.setdefault(order[-1], []).append(f"{name}_max")


class GenericSpace:
    name = "symbols"

    def __init__(self, meta: dict | None = None) -> None:
        g = (meta or {}).get("generic") or {}
        self.kinds: dict[str, list] = {k: [tuple(r) if isinstance(r, list) else r for r in v] for k, v in g.get("kinds", {}).items()}
        self.names: list[str] = list(g.get("features", []))
        self.col = {f: i for i, f in enumerate(self.names)}
        self.frozen = bool(self.names)
        self._contexts: dict[tuple, GenericContext] = {}
        self._place_words = set(self._words_of_place())

    # roles: "obj" (an object id of the world), "type" (an object type) or ("cat", [values])
    def learn(self, entries: Sequence[Entry]) -> None:
        values: dict[str, list[set]] = {}
        is_obj: dict[str, list[bool]] = {}
        is_objs: dict[str, list[bool]] = {}
        for e in entries:
            ids = {str(o["id"]) for o in e.context.objects}
            for g in e.groundings.values():
                for s in g.get("symbols", ()):
                    vs = values.setdefault(s[0], [set() for _ in s[1:]])
                    ob = is_obj.setdefault(s[0], [True] * (len(s) - 1))
                    obs = is_objs.setdefault(s[0], [True] * (len(s) - 1))
                    for i, a in enumerate(s[1:]):
                        vs[i].add(a)
                        ob[i] = ob[i] and a in ids
                        obs[i] = obs[i] and all(x in ids for x in a.split("+"))
        for k, vs in values.items():
            for i in range(len(vs)):
                # a set of objects: every value is "+"-joined ids and some value has several
                is_objs[k][i] = is_objs[k][i] and not is_obj[k][i] and any("+" in a for a in vs[i])
        types = {str(o.get("type", "")) for e in entries for o in e.context.objects}
        # categorical roles that share values share one domain (a spatial relation seen only as a
        # constraint's reference relation is still a candidate region); roles over object types take
        # the types of the phrase's world
        roles = [(k, i) for k, vs in values.items() for i in range(len(vs)) if not is_obj[k][i] and not is_objs[k][i]]
        comp = {r: {r} for r in roles}
        for a_ in roles:
            for b_ in roles:
                if a_ < b_ and (values[a_[0]][a_[1]] & values[b_[0]][b_[1]]) - NOT_APPLICABLE and comp[a_] is not comp[b_]:
                    merged = comp[a_] | comp[b_]
                    for r in merged:
                        comp[r] = merged
        self.kinds = {}
        for k, vs in values.items():
            rs: list = []
            for i in range(len(vs)):
                if is_obj[k][i]:
                    rs.append("obj")
                elif is_objs[k][i]:
                    rs.append("objs")
                elif vs[i] <= types and len(vs[i]) > 1:
                    rs.append("type")  # one value only ("na" colours) is a constant, not the world's types
                else:
                    rs.append(("cat", sorted(set().union(*(values[kk][ii] for kk, ii in comp[(k, i)])))))
            self.kinds[k] = rs
        self.names = self._feature_vocabulary(sorted(types))
        self.col = {f: i for i, f in enumerate(self.names)}
        self.frozen = True
        self._contexts = {}
        self._place_words = set(self._words_of_place())

    def _feature_vocabulary(self, types: list[str]) -> list[str]:
        names = ["bias", "in_child"]
        for k, roles in sorted(self.kinds.items()):
            names += [f"kind={k}", f"{k}:in_child"] + [f"{k}:contains:{k2}" for k2 in sorted(self.kinds)]
            for i, r in enumerate(roles):
                if r == "obj":
                    names += [f"{k}:{i}:type={t}" for t in types]
                    names += [f"{k}:{i}:{x}" for x in (
                        "child_object", "in_child_symbol", "type_word", "type_in_yield", "unique_type", "member_of_child_group")]
                    names += [f"{k}:{i}:place={q}" for q in PLACES] + [f"{k}:{i}:in_child_group={q}" for q in PLACES]
                    names += [f"{k}:{i}:in_sized_group"] + [f"{k}:{i}:in_sized_group={q}" for q in PLACES]
                    names += [f"{k}:{i}:{f}={q}:with={v}"
                              for f in ("place", "in_child_group", "in_sized_group") for q in PLACES for v in self._words_of_place()]
                    names += [f"{k}:{i}:rank={q}" for q in range(1, MAX_RANK + 1)] + [f"{k}:{i}:rrank={q}" for q in range(1, MAX_RANK + 1)]
                elif r == "objs":
                    names += [f"{k}:{i}:type={t}" for t in sorted({*types, "mixed"})]
                    names += [f"{k}:{i}:size={q}" for q in range(1, MAX_SIZE + 1)]
                    names += [f"{k}:{i}:arranged={a}" for a in ("all", "x", "y", "other")]
                    names += [f"{k}:{i}:{x}" for x in (
                        "in_child_symbol", "child_objects", "has_child_object", "type_word", "type_in_yield", "size_is_child_value",
                        "within_child_group")]
                    names += [f"{k}:{i}:place={q}" for q in PLACES]
                    names += [f"{k}:{i}:place={q}:with={v}" for q in PLACES for v in self._words_of_place()]
                else:
                    vals = types if r == "type" else r[1]
                    names += [f"{k}:{i}={v}" for v in vals] + [f"{k}:{i}={v}:in_child" for v in vals]
                    names += [f"{k}:{i}:{x}" for x in ("val_in_child", "val_word", "val_in_yield")]
        return names

    def _words_of_place(self) -> list[str]:
        """Values that may say where a thing is (spatial relations: "left", "center"): the non-numeric
        values of small categorical domains; paired with places, the model learns which means which."""
        vals = set()
        for roles in self.kinds.values():
            for r in roles:
                if isinstance(r, tuple) and len(r[1]) <= SMALL_CAT:
                    vals |= {v for v in r[1] if not v.isdigit() and v not in NOT_APPLICABLE}
        return sorted(vals)

    def meta(self) -> dict:
        return {"generic": {"kinds": {k: [list(r) if isinstance(r, tuple) else r for r in v] for k, v in self.kinds.items()}, "features": self.names}}

    def feature_names(self) -> list[str]:
        return self.names

    def context(self, e: Entry) -> GenericContext:
        # examples of one corpus share a few worlds: one context (and its prepared candidates) each
        key = tuple((str(o["id"]), str(o.get("type", "")), tuple(o.get("position", ()))) for o in e.context.objects)
        ctx = self._contexts.get(key)
        if ctx is None:
            ctx = self._contexts[key] = GenericContext(e.context.objects)
        return ctx

    def _domain(self, r, ctx: GenericContext) -> list[str]:
        if r == "obj":
            return ctx.ids
        if r == "objs":
            return list(ctx.groups)
        if r == "type":
            return ctx.types
        return r[1]

    def _world_kinds(self, ctx: GenericContext) -> tuple[list[str], list[str]]:
        """Kinds enumerated over the whole world, and kinds composed per phrase (too many otherwise)."""
        whole, composed = [], []
        for k, roles in sorted(self.kinds.items()):
            n = 1
            for r in roles:
                n *= max(1, len(self._domain(r, ctx)))
            (whole if n <= WORLD_CAP else composed).append(k)
        return whole, composed

    def _symbols(self, ctx: GenericContext) -> list[Symbol]:
        out: list[Symbol] = []
        whole, _composed = self._world_kinds(ctx)
        for k in whole:
            doms = [self._domain(r, ctx) for r in self.kinds[k]]
            out.extend((k, *args) for args in itertools.product(*doms))
        return out

    def _composed(self, children, ctx: GenericContext, have: dict) -> list[Symbol]:
        """Candidates of the large kinds from the values the children ground to."""
        _whole, composed = self._world_kinds(ctx)
        if not composed:
            return []
        child = {s for _p, g in children for s in g}
        args = {a for s in child for a in s[1:]}
        objs = {s[1] for s in child if s[0] == "object"}
        out: list[Symbol] = []
        for k in composed:
            doms = []
            for r in self.kinds[k]:
                if r == "obj":
                    d = sorted(objs | (args & set(ctx.ids)))
                elif r == "objs":
                    d = sorted(a for a in args if a in ctx.groups or ("+" in a and all(x in ctx.type for x in a.split("+"))))
                elif r == "type":
                    d = sorted(args & set(ctx.types))
                else:
                    d = sorted(args & set(r[1]))
                doms.append(d)
            # every role but at most one takes the children's values; that one, if categorical and
            # small, its whole domain ("right of" + the row a child grounds to)
            missing = [i for i, d in enumerate(doms) if not d]
            if len(missing) > 1:
                continue
            if missing:
                r = self.kinds[k][missing[0]]
                if not (isinstance(r, tuple) and len(r[1]) <= SMALL_CAT):
                    continue
                doms[missing[0]] = r[1]
            for combo in itertools.product(*doms):
                sym = (k, *combo)
                if sym not in have:
                    out.append(sym)
        return out

    def _prepare(self, ctx: GenericContext) -> dict:
        """Everything about a world's candidates that does not depend on the phrase: computed once."""
        prep = ctx.prepared.get(id(self))
        if prep is None:
            prep = ctx.prepared[id(self)] = self._build(self._symbols(ctx), ctx)
        return prep

    def _build(self, cands: list[Symbol], ctx: GenericContext) -> dict:
        col = self.col
        n, S = len(cands), len(self.names)
        U0 = np.zeros((n, S), dtype=np.float32)
        by_value: dict[str, list] = {}  # value -> [(cand, col_a, col_b)] for "names a child's object/value"
        by_word: dict[str, list] = {}  # word -> [(cand, col_word, col_yield)]
        by_arg: dict[str, list] = {}  # value -> cands having it among their arguments (or group members)
        child_object: dict[str, list] = {}
        members: list[tuple[int, int, int, frozenset]] = []  # (cand, col exact, col some, member ids)
        objects: list[tuple[int, str, str]] = []  # (cand, object id, column prefix) of object roles
        sized: dict[str, list] = {}  # a group size as a value -> [(cand, col)]
        within: list[tuple[int, int, frozenset]] = []  # (cand, col, member ids)
        groups_of: list[tuple[int, str, str]] = []  # (cand, group, column prefix) of object-set roles
        kind_in_child = np.zeros(n, dtype=np.int64)
        contains_col = {k2: np.zeros(n, dtype=np.int64) for k2 in self.kinds}
        for ci, s in enumerate(cands):
            k = s[0]
            fs = ["bias", f"kind={k}"]
            held = set(s[1:])
            for i, (a, r) in enumerate(zip(s[1:], self.kinds[k])):
                if r == "obj":
                    t = ctx.type.get(a, "")
                    fs += [f"{k}:{i}:type={t}", f"{k}:{i}:rank={min(ctx.rank.get(a, MAX_RANK), MAX_RANK)}",
                           f"{k}:{i}:rrank={min(ctx.rrank.get(a, MAX_RANK), MAX_RANK)}"]
                    if ctx.count.get(t, 0) == 1:
                        fs.append(f"{k}:{i}:unique_type")
                    fs += [f"{k}:{i}:place={q}" for q in ctx.place.get(a, ())]
                    objects.append((ci, a, f"{k}:{i}"))
                    child_object.setdefault(a, []).append((ci, col[f"{k}:{i}:child_object"]))
                    by_value.setdefault(a, []).append((ci, col[f"{k}:{i}:in_child_symbol"], -1))
                    by_word.setdefault(t, []).append((ci, col[f"{k}:{i}:type_word"], col[f"{k}:{i}:type_in_yield"]))
                elif r == "objs":
                    ids = a.split("+")
                    t, arranged, size = ctx.groups.get(a, (None, "other", len(ids)))
                    if t is None:
                        ts = {ctx.type.get(x, "") for x in ids}
                        t = ts.pop() if len(ts) == 1 else "mixed"
                    fs += [f"{k}:{i}:type={t}", f"{k}:{i}:size={min(size, MAX_SIZE)}", f"{k}:{i}:arranged={arranged}"]
                    fs += [f"{k}:{i}:place={q}" for q in ctx.group_place.get(a, ())]
                    sized.setdefault(str(size), []).append((ci, col[f"{k}:{i}:size_is_child_value"]))
                    within.append((ci, col[f"{k}:{i}:within_child_group"], frozenset(ids)))
                    groups_of.append((ci, a, f"{k}:{i}"))
                    by_value.setdefault(a, []).append((ci, col[f"{k}:{i}:in_child_symbol"], -1))
                    by_word.setdefault(t, []).append((ci, col[f"{k}:{i}:type_word"], col[f"{k}:{i}:type_in_yield"]))
                    members.append((ci, col[f"{k}:{i}:child_objects"], col[f"{k}:{i}:has_child_object"], frozenset(ids)))
                    held |= set(ids)
                else:
                    fs.append(f"{k}:{i}={a}")
                    by_value.setdefault(a, []).append((ci, col[f"{k}:{i}:val_in_child"], col.get(f"{k}:{i}={a}:in_child", -1)))
                    by_word.setdefault(a, []).append((ci, col[f"{k}:{i}:val_word"], col[f"{k}:{i}:val_in_yield"]))
            for a in held:
                by_arg.setdefault(a, []).append(ci)
            U0[ci, [col[f] for f in fs if f in col]] = 1
            kind_in_child[ci] = col[f"{k}:in_child"]
            for k2 in self.kinds:
                contains_col[k2][ci] = col[f"{k}:contains:{k2}"]

        def arr(d):
            return {key: np.array(v, dtype=np.int64).reshape(-1, 3 if v and len(v[0]) == 3 else 2) for key, v in d.items()}

        return {
            "cands": cands, "index": {s: i for i, s in enumerate(cands)}, "U0": U0,
            "by_value": arr(by_value), "by_word": arr(by_word), "child_object": arr(child_object),
            "by_arg": {a: set(v) for a, v in by_arg.items()}, "kind_in_child": kind_in_child,
            "contains_col": contains_col, "all": set(range(n)), "in_child": col["in_child"], "members": members,
            "objects": objects, "sized": arr(sized), "within": within, "groups": groups_of,
        }

    def candidates(self, phrase: Phrase, children, ctx: GenericContext):
        prep = self._prepare(ctx)
        cands, U = prep["cands"], self._fill(prep, phrase, children, ctx)
        extra = self._composed(children, ctx, prep["index"])
        if extra:
            more = self._build(extra, ctx)
            cands = cands + extra
            U = np.concatenate([U, self._fill(more, phrase, children, ctx)], axis=0)
        return cands, U

    def _fill(self, prep: dict, phrase: Phrase, children, ctx: GenericContext) -> np.ndarray:
        """The world's rows plus what depends on this phrase: its words and its children's groundings."""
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
        child_objs = {s[1] for s in child if s[0] == "object"}
        for a in child_objs:
            m = prep["child_object"].get(a)
            if m is not None:
                U[m[:, 0], m[:, 1]] = 1
        if child_objs:
            for ci, c_exact, c_some, ids in prep["members"]:
                if ids == child_objs:
                    U[ci, c_exact] = 1
                if ids & child_objs:
                    U[ci, c_some] = 1
        said = [v for v in child_args if v in self._place_words]
        if said:
            col = self.col
            for ci, oid, pre in prep["objects"]:
                for q in ctx.place.get(oid, ()):
                    for v in said:
                        U[ci, col[f"{pre}:place={q}:with={v}"]] = 1
            for ci, gid, pre in prep["groups"]:
                for q in ctx.group_place.get(gid, ()):
                    for v in said:
                        U[ci, col[f"{pre}:place={q}:with={v}"]] = 1
        groups = [frozenset(a.split("+")) for a in child_args if "+" in a]
        if groups:
            col = self.col
            pos = ctx.pos
            for ci, oid, pre in prep["objects"]:
                for g in groups:
                    if oid in g:
                        U[ci, col[f"{pre}:member_of_child_group"]] = 1
                        # its place in that group: "the middle block of the row"
                        for ax, name in ((0, "x"), (1, "y")):
                            order = sorted(g, key=lambda i: (pos[i][ax], i))
                            qs = []
                            if oid == order[0]:
                                qs.append(f"{name}_min")
                            if oid == order[-1]:
                                qs.append(f"{name}_max")
                            if len(order) % 2 == 1 and oid == order[len(order) // 2]:
                                qs.append(f"{name}_mid")
                            for q in qs:
                                U[ci, col[f"{pre}:in_child_group={q}"]] = 1
                                for v in said:
                                    U[ci, col[f"{pre}:in_child_group={q}:with={v}"]] = 1
            for ci, c, ids in prep["within"]:
                if any(ids < g for g in groups):
                    U[ci, c] = 1
        sizes = {int(a) for a in child_args if a.isdigit()}
        if sizes:
            # "the five blocks on the right": members of a world group of that size, by its place
            col = self.col
            member_of: dict[str, set[str]] = {}
            for g, (_t, _arr, size) in ctx.groups.items():
                if size in sizes:
                    for oid in g.split("+"):
                        member_of.setdefault(oid, set()).update(["", *ctx.group_place.get(g, ())])
            for ci, oid, pre in prep["objects"]:
                for q in member_of.get(oid, ()):
                    U[ci, col[f"{pre}:in_sized_group" + (f"={q}" if q else "")]] = 1
                    if q:
                        for v in said:
                            U[ci, col[f"{pre}:in_sized_group={q}:with={v}"]] = 1
        for a in child_args:
            m = prep["sized"].get(a)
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
        return U
