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
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .corpus import Entry
from .dcg import Rows
from .symbols import Symbol
from .tree import Phrase

MAX_RANK = 4
MAX_SIZE = 12
PLACES = ("x_min", "x_max", "x_mid", "y_min", "y_max", "y_mid")  # group sizes above this share one feature
WORLD_CAP = 400  # a kind with more candidates over a whole world is composed from the children
SMALL_CAT = 24  # a categorical domain this small is enumerated in full when composing
# an object's ordinal along a direction, among its type or within a child's group, and by distance from
# the robot (nearest first, farthest first): matched against an index a child names ("the third from the left")
DIRECTIONS = ("x_asc", "x_desc", "y_asc", "y_desc")
NTH = (*(f"nth_of_type={d}" for d in DIRECTIONS), *(f"nth_in_group={d}" for d in DIRECTIONS), "nth_near", "nth_far")
EXTRA_CACHE = 4096  # composed candidate lists kept per world
NOT_APPLICABLE = {"na"}  # h2sl's "not applicable" value: shared by unrelated roles, so no evidence of one domain


class GenericContext:
    def __init__(self, objects: Sequence[dict]) -> None:
        self.ids = [str(o["id"]) for o in objects]
        self.oid_index = {o: j for j, o in enumerate(self.ids)}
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
        self.nth: dict[str, dict[str, int]] = {i: {} for i in self.ids}
        for t in set(self.type.values()):
            for d, order in ordered([i for i in self.ids if self.type[i] == t], pos).items():
                for k, i in enumerate(order):
                    self.nth[i][d] = k + 1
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

    def group(self, a: str) -> tuple[str, str, int]:
        """(type, arrangement, size) of the group "a+b+c": a suggested group's own, else its objects' one
        type ("mixed" when they differ), arrangement "other"."""
        ids = a.split("+")
        t, arranged, size = self.groups.get(a, (None, "other", len(ids)))
        if t is None:
            ts = {self.type.get(x, "") for x in ids}
            t = ts.pop() if len(ts) == 1 else "mixed"
        return t, arranged, size


def ordered(ids, pos: dict) -> dict[str, list[str]]:
    """The objects in order along each of DIRECTIONS (ties broken by id)."""
    out = {}
    for ax, name in ((0, "x"), (1, "y")):
        order = sorted(ids, key=lambda i: (pos[i][ax], i))
        out[f"{name}_asc"] = order
        out[f"{name}_desc"] = sorted(ids, key=lambda i: (-pos[i][ax], i))
    return out


class GenericSpace:
    name = "symbols"

    def __init__(self, meta: dict | None = None) -> None:
        g = (meta or {}).get("generic") or {}
        self.kinds: dict[str, list] = {k: [tuple(r) if isinstance(r, list) else r for r in v] for k, v in g.get("kinds", {}).items()}
        self.names: list[str] = list(g.get("features", []))
        self.role_types: dict[str, list[list[str]]] = {
            k: [list(t) for t in v] for k, v in g.get("role_types", {}).items()}
        self.col = {f: i for i, f in enumerate(self.names)}
        self.frozen = bool(self.names)
        self._contexts: dict[tuple, GenericContext] = {}
        self._vocabulary_changed()

    # roles: "obj" (an object id of the world), "type" (an object type) or ("cat", [values])
    def learn(self, entries: Sequence[Entry]) -> None:
        values: dict[str, list[set]] = {}
        is_obj: dict[str, list[bool]] = {}
        is_objs: dict[str, list[bool]] = {}
        role_types: dict[str, list[set]] = {}  # the object types each role held
        for e in entries:
            ids = {str(o["id"]) for o in e.context.objects}
            type_of = {str(o["id"]): str(o.get("type", "")) for o in e.context.objects}
            for g in e.groundings.values():
                for s in g.get("symbols", ()):
                    rt = role_types.setdefault(s[0], [set() for _ in s[1:]])
                    for i, a in enumerate(s[1:]):
                        if a in type_of:
                            rt[i].add(type_of[a])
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
        self.role_types = {k: [sorted(t) for t in role_types[k]] for k in self.kinds}
        self.names = self._feature_vocabulary(sorted(types))
        self.col = {f: i for i, f in enumerate(self.names)}
        self.frozen = True
        self._contexts = {}
        self._vocabulary_changed()

    def _vocabulary_changed(self) -> None:
        self._place_words = set(self._words_of_place())
        # an object role's phrase-dependent features, by suffix of "<kind>:<role>:"
        self._obj_suffixes = ["member_of_child_group", "in_sized_group"]
        self._obj_suffixes += [f"{f}={q}" for f in ("in_child_group", "in_sized_group") for q in PLACES]
        self._obj_suffixes += [f"{f}={q}:with={v}" for f in ("in_child_group", "in_sized_group")
                               for q in PLACES for v in self._words_of_place()]
        self._obj_suffixes += [*NTH, *(f"{n}:with={v}" for n in NTH for v in self._words_of_place())]
        self._obj_index = {x: i for i, x in enumerate(self._obj_suffixes)}
        self._pre_cols: dict[str, np.ndarray] = {}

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
                    names += [f"{k}:{i}:{n}" for n in NTH]
                    names += [f"{k}:{i}:{n}:with={v}" for n in NTH for v in self._words_of_place()]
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
        return {"generic": {"kinds": {k: [list(r) if isinstance(r, tuple) else r for r in v] for k, v in self.kinds.items()},
                            "features": self.names, "role_types": self.role_types}}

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
        key = ("kinds", id(self))
        if key not in ctx.prepared:
            whole, composed = [], []
            for k, roles in sorted(self.kinds.items()):
                n = 1
                for r in roles:
                    n *= max(1, len(self._domain(r, ctx)))
                (whole if n <= WORLD_CAP else composed).append(k)
            ctx.prepared[key] = (whole, composed)
        return ctx.prepared[key]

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
            for i, r in enumerate(self.kinds[k]):
                if r == "obj":
                    # the children's objects, and the one object of a type this role held (the robot
                    # as a constraint's payload: no phrase names it)
                    held = self.role_types.get(k, [[]] * len(self.kinds[k]))[i]
                    alone = {o for o in ctx.ids if ctx.type[o] in held and ctx.count[ctx.type[o]] == 1}
                    d = sorted(objs | (args & set(ctx.ids)) | alone)
                elif r == "objs":
                    d = sorted(a for a in args if a in ctx.groups or ("+" in a and all(x in ctx.type for x in a.split("+"))))
                elif r == "type":
                    d = sorted(args & set(ctx.types))
                else:
                    d = sorted(args & set(r[1]))
                doms.append(d)
            # roles take the children's values; a role no child names, if categorical and small, its
            # whole domain ("right of" + the row a child grounds to), while the candidates stay few
            missing = [i for i, d in enumerate(doms) if not d]
            small = [isinstance(r, tuple) and len(r[1]) <= SMALL_CAT for r in self.kinds[k]]
            if not all(small[i] for i in missing):
                continue
            for i in missing:
                doms[i] = self.kinds[k][i][1]
            for i, r in enumerate(self.kinds[k]):
                if isinstance(r, tuple) and i not in missing:  # "not applicable" needs no child to name it
                    doms[i] = sorted(set(doms[i]) | (NOT_APPLICABLE & set(r[1])))
            if math.prod(len(d) for d in doms) > WORLD_CAP:
                continue
            for combo in itertools.product(*doms):
                sym = (k, *combo)
                if sym not in have:
                    out.append(sym)
        return out

    def _prepare(self, ctx: GenericContext) -> "Prepared":
        """Everything about a world's candidates that does not depend on the phrase: computed once."""
        prep = ctx.prepared.get(id(self))
        if prep is None:
            prep = ctx.prepared[id(self)] = self._build(self._symbols(ctx), ctx)
        return prep

    def _prepare_extra(self, extra: list[Symbol], ctx: GenericContext) -> "Prepared":
        """The composed candidates of a phrase; phrases whose children ground alike share them."""
        key = (id(self), tuple(extra))
        prep = ctx.prepared.get(key)
        if prep is None:
            if len(ctx.prepared) > EXTRA_CACHE:  # a long-lived grounder meets ever new children
                ctx.prepared = {k: v for k, v in ctx.prepared.items() if k in (id(self), ("kinds", id(self)))}
            prep = ctx.prepared[key] = self._build(extra, ctx)
        return prep

    def _object_columns(self, pre: str) -> np.ndarray:
        """The columns of an object role's phrase-dependent features, in ``_OBJ_SUFFIXES`` order."""
        cols = self._pre_cols.get(pre)
        if cols is None:
            cols = self._pre_cols[pre] = np.array([self.col[f"{pre}:{s}"] for s in self._obj_suffixes], dtype=np.int64)
        return cols

    def _build(self, cands: list[Symbol], ctx: GenericContext) -> "Prepared":
        """Each candidate's own feature columns (its row of the world's base matrix) and the tables that
        turn a phrase's words and children into column indices without visiting every candidate."""
        col = self.col
        S = len(self.names)
        place_words = self._words_of_place()
        oid_index = ctx.oid_index
        base_r: list[int] = []
        base_c: list[int] = []
        by_value: dict[str, list] = {}  # value -> [(cand, col_a, col_b)] for "names a child's object/value"
        by_word: dict[str, list] = {}  # word -> [(cand, col_word, col_yield)]
        by_arg: dict[str, list] = {}  # value -> cands having it among their arguments (or group members)
        child_object: dict[str, list] = {}
        sized: dict[str, list] = {}  # a group size as a value -> [(cand, col)]
        obj_rows: list[tuple[int, int, int]] = []  # (cand, object index, role prefix index) of object roles
        pres: list[str] = []
        grp_rows: list[tuple[int, int, int, int]] = []  # (cand, col exact, col some, col within) of object-set roles
        grp_members: list[list[int]] = []
        grp_size: list[int] = []
        place_with: dict[str, list] = {v: [] for v in place_words}  # said value -> [(cand, col)]
        kind_in_child = np.zeros(len(cands), dtype=np.int64)
        contains_col = {k2: np.zeros(len(cands), dtype=np.int64) for k2 in self.kinds}
        for ci, s in enumerate(cands):
            k = s[0]
            fs = ["bias", f"kind={k}"]
            held = set(s[1:])
            for i, (a, r) in enumerate(zip(s[1:], self.kinds[k])):
                pre = f"{k}:{i}"
                if r == "obj":
                    t = ctx.type.get(a, "")
                    fs += [f"{pre}:type={t}", f"{pre}:rank={min(ctx.rank.get(a, MAX_RANK), MAX_RANK)}",
                           f"{pre}:rrank={min(ctx.rrank.get(a, MAX_RANK), MAX_RANK)}"]
                    if ctx.count.get(t, 0) == 1:
                        fs.append(f"{pre}:unique_type")
                    fs += [f"{pre}:place={q}" for q in ctx.place.get(a, ())]
                    if pre not in pres:
                        pres.append(pre)
                    if a in oid_index:
                        obj_rows.append((ci, oid_index[a], pres.index(pre)))
                    for q in ctx.place.get(a, ()):
                        for v in place_words:
                            place_with[v].append((ci, col[f"{pre}:place={q}:with={v}"]))
                    child_object.setdefault(a, []).append((ci, col[f"{pre}:child_object"]))
                    by_value.setdefault(a, []).append((ci, col[f"{pre}:in_child_symbol"], -1))
                    by_word.setdefault(t, []).append((ci, col[f"{pre}:type_word"], col[f"{pre}:type_in_yield"]))
                elif r == "objs":
                    ids = a.split("+")
                    t, arranged, size = ctx.group(a)
                    fs += [f"{pre}:type={t}", f"{pre}:size={min(size, MAX_SIZE)}", f"{pre}:arranged={arranged}"]
                    fs += [f"{pre}:place={q}" for q in ctx.group_place.get(a, ())]
                    for q in ctx.group_place.get(a, ()):
                        for v in place_words:
                            place_with[v].append((ci, col[f"{pre}:place={q}:with={v}"]))
                    sized.setdefault(str(size), []).append((ci, col[f"{pre}:size_is_child_value"]))
                    grp_rows.append((ci, col[f"{pre}:child_objects"], col[f"{pre}:has_child_object"],
                                     col[f"{pre}:within_child_group"]))
                    members = set(ids)
                    grp_members.append(sorted(oid_index[x] for x in members if x in oid_index))
                    grp_size.append(len(members))
                    by_value.setdefault(a, []).append((ci, col[f"{pre}:in_child_symbol"], -1))
                    by_word.setdefault(t, []).append((ci, col[f"{pre}:type_word"], col[f"{pre}:type_in_yield"]))
                    held |= members
                else:
                    fs.append(f"{pre}={a}")
                    named = (ci, col[f"{pre}:val_in_child"], col.get(f"{pre}={a}:in_child", -1))
                    by_value.setdefault(a, []).append(named)
                    by_word.setdefault(a, []).append((ci, col[f"{pre}:val_word"], col[f"{pre}:val_in_yield"]))
            for a in held:
                by_arg.setdefault(a, []).append(ci)
            cs = sorted({col[f] for f in fs if f in col})
            base_r += [ci] * len(cs)
            base_c += cs
            kind_in_child[ci] = col[f"{k}:in_child"]
            for k2 in self.kinds:
                contains_col[k2][ci] = col[f"{k}:contains:{k2}"]

        def arr(d: dict, w: int) -> dict:
            return {key: np.array(v, dtype=np.int64).reshape(-1, w) for key, v in d.items()}

        n = len(cands)
        gm = np.zeros((len(grp_rows), len(ctx.ids)), dtype=bool)
        for g, ms in enumerate(grp_members):
            gm[g, ms] = True
        obj = np.array(obj_rows, dtype=np.int64).reshape(-1, 3)
        base_r_a, base_c_a = np.array(base_r, dtype=np.int64), np.array(base_c, dtype=np.int64)
        return Prepared(
            cands=cands, index={s: i for i, s in enumerate(cands)},
            base=_csr(base_r_a, base_c_a, n, S), base_keys=base_r_a * S + base_c_a,
            in_child=col["in_child"], kind_in_child=kind_in_child, contains_col=contains_col,
            by_arg={a: np.array(sorted(set(v)), dtype=np.int64) for a, v in by_arg.items()},
            by_value=arr(by_value, 3), by_word=arr(by_word, 3), child_object=arr(child_object, 2), sized=arr(sized, 2),
            place_with={v: np.array(e, dtype=np.int64).reshape(-1, 2) for v, e in place_with.items() if e},
            obj_ci=obj[:, 0], obj_oid=obj[:, 1],
            obj_cols=(np.stack([self._object_columns(p) for p in pres])[obj[:, 2]] if len(obj)
                      else np.zeros((0, len(self._obj_suffixes)), np.int64)),
            obj_at=[np.flatnonzero(obj[:, 1] == j) for j in range(len(ctx.ids))],
            grp=np.array(grp_rows, dtype=np.int64).reshape(-1, 4), grp_members=gm,
            grp_size=np.array(grp_size, dtype=np.int64),
        )

    def candidates(self, phrase: Phrase, children, ctx: GenericContext) -> tuple[list[Symbol], Rows]:
        """The world's candidates (base rows shared by all its phrases) plus those composed for this
        phrase; the phrase's own entries: what its words and its children's groundings switch on."""
        prep = self._prepare(ctx)
        S = len(self.names)
        child: set = set()
        for _p, g in children:
            child |= set(g)
        said = self._place_words & {a for s in child for a in s[1:]}
        keys = [self._phrase_keys(prep, phrase, child, said, ctx)]
        cands = prep.cands
        extra = self._composed(children, ctx, prep.index)
        if extra:
            more = self._prepare_extra(extra, ctx)
            off = len(prep.cands) * S
            keys += [more.base_keys + off, self._phrase_keys(more, phrase, child, said, ctx) + off]
            cands = cands + extra
        k = np.sort(np.concatenate(keys))  # sorted and deduplicated (np.unique hashes: ten times slower here)
        k = k[np.concatenate(([True], k[1:] != k[:-1]))] if len(k) else k
        return cands, Rows(prep.base, _csr(k // S, k % S, len(cands), S))

    def _phrase_keys(self, prep: "Prepared", phrase: Phrase, child: set, said: set, ctx: GenericContext) -> np.ndarray:
        """``row * S + column`` of every feature the phrase switches on among ``prep``'s candidates
        (may repeat; binary features, so a repeat means the same)."""
        S = len(self.names)
        rows: list[np.ndarray] = []
        cols: list[np.ndarray] = []

        def put(r: np.ndarray, c) -> None:
            rows.append(r)
            cols.append(np.full(len(r), c, dtype=np.int64) if np.ndim(c) == 0 else c)

        def put_pairs(m: np.ndarray | None) -> None:
            if m is not None and len(m):
                rows.append(m[:, 0])
                cols.append(m[:, 1])

        index = prep.index
        hit = np.array([index[s] for s in child if s in index], dtype=np.int64)
        if len(hit):
            put(hit, prep.in_child)
            put(hit, prep.kind_in_child[hit])
        for c in child:
            if c[0] not in prep.contains_col:
                continue
            inside = None
            for a in set(c[1:]):
                got = prep.by_arg.get(a)
                if got is None:
                    inside = np.zeros(0, dtype=np.int64)
                    break
                inside = got if inside is None else np.intersect1d(inside, got, assume_unique=True)
            if inside is None:
                inside = np.arange(len(prep.cands))
            if len(inside):
                put(inside, prep.contains_col[c[0]][inside])
        child_args = {a for s in child for a in s[1:]}
        child_objs = {s[1] for s in child if s[0] == "object"}
        for a in child_objs:
            put_pairs(prep.child_object.get(a))
        oid_index = ctx.oid_index
        if child_objs and len(prep.grp):
            v = np.zeros(len(ctx.ids), dtype=bool)
            v[[oid_index[o] for o in child_objs if o in oid_index]] = True
            some = (prep.grp_members & v).any(axis=1)
            put(prep.grp[some, 0], prep.grp[some, 2])
            if all(o in oid_index for o in child_objs):
                exact = (prep.grp_members == v).all(axis=1) & (prep.grp_size == len(child_objs))
                put(prep.grp[exact, 0], prep.grp[exact, 1])
        for w in said:
            put_pairs(prep.place_with.get(w))
        sfx = self._obj_index
        groups = [frozenset(a.split("+")) for a in child_args if "+" in a]
        for g in groups:
            gv = np.zeros(len(ctx.ids), dtype=bool)
            gv[[oid_index[o] for o in g if o in oid_index]] = True
            on = np.flatnonzero(gv[prep.obj_oid])
            put(prep.obj_ci[on], prep.obj_cols[on, sfx["member_of_child_group"]])
            # its place in that group: "the middle block of the row"
            for ax, name in ((0, "x"), (1, "y")):
                order = sorted((i for i in g if i in ctx.pos), key=lambda i: (ctx.pos[i][ax], i))
                if not order:
                    continue
                at = [(order[0], f"{name}_min"), (order[-1], f"{name}_max")]
                if len(order) % 2 == 1:
                    at.append((order[len(order) // 2], f"{name}_mid"))
                for oid, q in at:
                    on = prep.obj_at[oid_index[oid]]
                    put(prep.obj_ci[on], prep.obj_cols[on, sfx[f"in_child_group={q}"]])
                    for w in said:
                        put(prep.obj_ci[on], prep.obj_cols[on, sfx[f"in_child_group={q}:with={w}"]])
            if len(prep.grp):
                inside = ~(prep.grp_members & ~gv).any(axis=1) & (prep.grp_size < len(g))
                put(prep.grp[inside, 0], prep.grp[inside, 3])
        sizes = {int(a) for a in child_args if a.isdigit()}
        if sizes:
            # "the five blocks on the right": members of a world group of that size, by its place
            member_of: dict[str, set[str]] = {}
            for g, (_t, _arr, size) in ctx.groups.items():
                if size in sizes:
                    for oid in g.split("+"):
                        member_of.setdefault(oid, set()).update(["", *ctx.group_place.get(g, ())])
            for oid, qs in member_of.items():
                if oid not in oid_index:
                    continue
                on = prep.obj_at[oid_index[oid]]
                if not len(on):
                    continue
                for q in qs:
                    put(prep.obj_ci[on], prep.obj_cols[on, sfx["in_sized_group" + (f"={q}" if q else "")]])
                    if q:
                        for w in said:
                            put(prep.obj_ci[on], prep.obj_cols[on, sfx[f"in_sized_group={q}:with={w}"]])
        if sizes:
            hits: dict[str, list[str]] = {}  # object id -> NTH features it has
            for oid in ctx.ids:
                hs = [f"nth_of_type={d}" for d, k in ctx.nth[oid].items() if k in sizes]
                if ctx.rank.get(oid) in sizes:
                    hs.append("nth_near")
                if ctx.rrank.get(oid) in sizes:
                    hs.append("nth_far")
                if hs:
                    hits[oid] = hs
            for g in groups:
                for d, order in ordered([i for i in g if i in ctx.pos], ctx.pos).items():
                    for k, oid in enumerate(order):
                        if k + 1 in sizes:
                            hits.setdefault(oid, []).append(f"nth_in_group={d}")
            for oid, hs in hits.items():
                on = prep.obj_at[oid_index[oid]]
                if not len(on):
                    continue
                for h in hs:
                    put(prep.obj_ci[on], prep.obj_cols[on, sfx[h]])
                    for w in said:
                        put(prep.obj_ci[on], prep.obj_cols[on, sfx[f"{h}:with={w}"]])
        for a in child_args:
            put_pairs(prep.sized.get(a))
            m = prep.by_value.get(a)
            if m is not None:
                put_pairs(m[:, :2])
                put_pairs(m[m[:, 2] >= 0][:, [0, 2]])
        words = {w.text for w in phrase.words}
        for w in {w.text for w in phrase.leaves()}:
            m = prep.by_word.get(w)
            if m is not None:
                put_pairs(m[:, [0, 1 if w in words else 2]])
        if not rows:
            return np.zeros(0, dtype=np.int64)
        return np.concatenate(rows) * S + np.concatenate(cols)


@dataclass
class Prepared:
    """A list of candidates over one world: their base rows and the lookup tables of their phrase features."""

    cands: list[Symbol]
    index: dict[Symbol, int]
    base: object  # scipy CSR (candidates x symbol features)
    base_keys: np.ndarray  # row * S + column of the base entries
    in_child: int
    kind_in_child: np.ndarray  # per candidate: column of "<kind>:in_child"
    contains_col: dict[str, np.ndarray]  # child kind -> per candidate: column of "<kind>:contains:<child kind>"
    by_arg: dict[str, np.ndarray]  # value -> candidates holding it (sorted)
    by_value: dict[str, np.ndarray]  # value -> (cand, col, col or -1)
    by_word: dict[str, np.ndarray]  # word -> (cand, col own word, col word below)
    child_object: dict[str, np.ndarray]  # object id -> (cand, col)
    sized: dict[str, np.ndarray]  # group size -> (cand, col)
    place_with: dict[str, np.ndarray]  # place word -> (cand, col)
    obj_ci: np.ndarray  # per object role: candidate
    obj_oid: np.ndarray  # per object role: object index in the world
    obj_cols: np.ndarray  # per object role: its columns in _obj_suffixes order
    obj_at: list[np.ndarray]  # per world object: its object roles
    grp: np.ndarray  # per object-set role: (cand, col exact, col some, col within)
    grp_members: np.ndarray  # per object-set role: bool over the world's objects
    grp_size: np.ndarray  # per object-set role: number of member ids


def _csr(rows: np.ndarray, cols: np.ndarray, n: int, S: int):
    """A binary CSR matrix from entries sorted by row (and column within a row)."""
    from scipy.sparse import csr_matrix

    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    return csr_matrix((np.ones(len(cols)), cols.astype(np.int32), indptr.astype(np.int32)), shape=(n, S))
