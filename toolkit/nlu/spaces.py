"""The symbol spaces of the three models: perception (detector classes), annotation (exists, relations,
regions) and behavior (objects, regions and behaviors of one world). Each proposes a phrase's candidates
and computes their feature vectors in one vectorized pass."""

from __future__ import annotations

from functools import lru_cache
from typing import Sequence

import numpy as np

from ..classes import BEHAVIOR_TYPES, CLASS_NAMES, RELATIONS
from ..messages import WorldHypothesis
from .build import head_class
from .lexicon import CLASS_TOKENS, SOURCE_INSIDE
from .spatial import relation_matrices, robot_distances
from .symbols import Symbol
from .tree import Phrase

NC, NR, NB = len(CLASS_NAMES), len(RELATIONS), len(BEHAVIOR_TYPES)
CI = {c: i for i, c in enumerate(CLASS_NAMES)}
RI = {r: i for i, r in enumerate(RELATIONS)}
BI = {b: i for i, b in enumerate(BEHAVIOR_TYPES)}


class _Cols:
    """Named column blocks of a feature vector."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.at: dict[str, int] = {}

    def add(self, name: str, values: Sequence[str] | None = None) -> int:
        start = len(self.names)
        if values is None:
            self.names.append(name)
        else:
            self.names.extend(f"{name}={v}" for v in values)
        self.at[name] = start
        return start


@lru_cache(maxsize=4096)
def _lex(p: Phrase) -> tuple[np.ndarray, int]:
    """Classes a phrase's own words may name (token match) and the class its nouns name (longest match)."""
    tok = np.zeros(NC, dtype=bool)
    for w in p.words:
        for c in CLASS_TOKENS.get(w.text, ()):
            tok[CI[c]] = True
    h = head_class(p) if p.label == "NP" else None
    return tok, (CI[h] if h else -1)


# ---- perception ---------------------------------------------------------------------------------

class PerceptionSpace:
    name = "perception"

    def __init__(self) -> None:
        c = _Cols()
        self.c_cls = c.add("cls", CLASS_NAMES)
        self.c_child = c.add("in_child")
        self.c_lex = c.add("lex_token")
        self.c_head = c.add("lex_head")
        self.c_bias = c.add("bias")
        self.cols = c
        self.cands: list[Symbol] = [(n,) for n in CLASS_NAMES]

    def feature_names(self) -> list[str]:
        return self.cols.names

    def candidates(self, phrase, children, ctx):
        U = np.zeros((NC, len(self.cols.names)), dtype=np.float32)
        U[np.arange(NC), self.c_cls + np.arange(NC)] = 1
        for _kp, g in children:
            for s in g:
                if s[0] in CI:
                    U[CI[s[0]], self.c_child] = 1
        tok, head = _lex(phrase)
        U[:, self.c_lex] = tok
        if head >= 0:
            U[head, self.c_head] = 1
        U[:, self.c_bias] = 1
        return self.cands, U


# ---- annotation ---------------------------------------------------------------------------------

class AnnotationSpace:
    name = "annotation"

    def __init__(self) -> None:
        c = _Cols()
        self.k_ex, self.k_reg, self.k_rel = c.add("kind_exists"), c.add("kind_region"), c.add("kind_relation")
        self.e_cls = c.add("e_cls", CLASS_NAMES)
        self.e_child = c.add("e_in_child")
        self.e_lex = c.add("e_lex_token")
        self.e_head = c.add("e_lex_head")
        self.g_rel = c.add("g_rel", RELATIONS)
        # the relation of a region around a container-like class ("from the bucket" is inside it,
        # "from the table" on it)
        self.g_rel_cont = c.add("g_rel_container", RELATIONS)
        self.g_cls_child = c.add("g_class_in_child")
        self.g_cls_head = c.add("g_class_is_np_child_head")
        self.g_child = c.add("g_in_child")
        self.r_rel = c.add("r_rel", RELATIONS)
        self.r_child = c.add("r_in_child")
        self.r_subj = c.add("r_subject_in_np_child")
        self.r_ref = c.add("r_region_in_pp_child")
        self.r_both = c.add("r_subject_and_region")
        self.bias = c.add("bias")
        self.cols = c

    def feature_names(self) -> list[str]:
        return self.cols.names

    def candidates(self, phrase, children, ctx):
        child_syms = set().union(*[g for _p, g in children]) if children else set()
        child_cls = sorted({s[1] for s in child_syms if s[0] == "exists"})
        np_cls = {s[1] for kp, g in children if kp.label == "NP" for s in g if s[0] == "exists"}
        np_heads = set()
        for kp, g in children:
            if kp.label == "NP":
                from .build import np_head

                h = np_head(kp)
                if h:
                    np_heads.add(h)
        pp_regions = {(s[1], s[2]) for kp, g in children if kp.label == "PP" for s in g if s[0] == "region"}
        cands: list[Symbol] = [("exists", n) for n in CLASS_NAMES]
        cands += [("region", r, c) for r in RELATIONS for c in child_cls]
        rel_c = {(r, a, b) for r in RELATIONS for a in child_cls for b in child_cls}
        rel_c |= {s for s in child_syms if s[0] in RI}
        cands += sorted(rel_c)
        n = len(cands)
        U = np.zeros((n, len(self.cols.names)), dtype=np.float32)
        U[:, self.bias] = 1
        U[:NC, self.k_ex] = 1
        U[np.arange(NC), self.e_cls + np.arange(NC)] = 1
        tok, head = _lex(phrase)
        U[:NC, self.e_lex] = tok
        if head >= 0:
            U[head, self.e_head] = 1
        for i, s in enumerate(cands):
            if s in child_syms:
                U[i, self.e_child if s[0] == "exists" else self.g_child if s[0] == "region" else self.r_child] = 1
            if s[0] == "region":
                U[i, self.k_reg] = 1
                U[i, self.g_rel + RI[s[1]]] = 1
                if s[2] in SOURCE_INSIDE:
                    U[i, self.g_rel_cont + RI[s[1]]] = 1
                U[i, self.g_cls_child] = s[2] in np_cls
                U[i, self.g_cls_head] = s[2] in np_heads
            elif s[0] in RI:
                U[i, self.k_rel] = 1
                U[i, self.r_rel + RI[s[0]]] = 1
                subj = s[1] in np_heads
                ref = (s[0], s[2]) in pp_regions
                U[i, self.r_subj] = subj
                U[i, self.r_ref] = ref
                U[i, self.r_both] = subj and ref
        return cands, U


# ---- behavior -----------------------------------------------------------------------------------

class WorldContext:
    """Per-world arrays computed once: class one-hots, relation matrices, distances, hypothesized flags."""

    def __init__(self, world: WorldHypothesis) -> None:
        self.world = world
        self.ids = [o.id for o in world.objects]
        self.index = {o: i for i, o in enumerate(self.ids)}
        self.n = n = len(self.ids)
        self.cls = np.array([CI.get(o.class_name, -1) for o in world.objects], dtype=np.int64)
        self.onehot = np.zeros((n, NC), dtype=np.float32)
        ok = self.cls >= 0
        self.onehot[np.arange(n)[ok], self.cls[ok]] = 1
        R = relation_matrices(world) if n else {r: np.zeros((0, 0), bool) for r in RELATIONS}
        self.R = np.stack([R[r] for r in RELATIONS]) if n else np.zeros((NR, 0, 0), bool)
        self.dist = robot_distances(world) if n else np.zeros(0)
        self.pred = np.array([o.is_predicted for o in world.objects], dtype=np.float32)
        self.container = np.array([o.class_name in SOURCE_INSIDE for o in world.objects], dtype=bool)
        self.pred_b = np.tile(self.pred, NB)
        self.beh_type_idx = np.repeat(np.arange(NB), n)
        self.obj_syms: list[Symbol] = [("object", i) for i in self.ids]
        self.beh_syms: list[Symbol] = [(b, i) for b in BEHAVIOR_TYPES for i in self.ids]

    def signature(self) -> tuple:
        """All of the world the behavior model reads: each object's id, class and whether it is
        hypothesized, the relation matrices, and the order of the objects by distance from the robot
        (``candidates`` ranks by it). Two worlds with one signature get the same behaviors, whatever
        their positions, weights or the robot's exact pose."""
        objs = tuple((o.id, o.class_name, o.is_predicted) for o in self.world.objects)
        return objs, self.R.tobytes(), np.argsort(self.dist, kind="stable").tobytes()


class BehaviorSpace:
    name = "behavior"

    def __init__(self) -> None:
        c = _Cols()
        self.k_obj, self.k_reg, self.k_beh = c.add("kind_object"), c.add("kind_region"), c.add("kind_behavior")
        self.o_cls = c.add("o_cls", CLASS_NAMES)
        self.o_lex = c.add("o_lex_token")
        self.o_head = c.add("o_lex_head")
        self.o_np = c.add("o_in_np_child")
        self.o_pp = c.add("o_in_pp_child")
        self.o_sat = c.add("o_satisfies_child_region")
        self.o_np_sat = c.add("o_in_np_child_and_satisfies")
        self.o_pred = c.add("o_hypothesized")
        self.g_rel = c.add("g_rel", RELATIONS)
        self.g_rel_cont = c.add("g_rel_container", RELATIONS)
        self.g_obj = c.add("g_object_in_child")
        self.g_child = c.add("g_in_child")
        self.b_type = c.add("b_type", BEHAVIOR_TYPES)
        self.b_tgt = c.add("b_target_in_child")
        self.b_child = c.add("b_in_child")
        self.b_rank = c.add("b_rank", ("0", "1", "2+"))
        self.b_pred = c.add("b_hypothesized")
        self.b_tgt_pred = c.add("b_target_in_child_hypothesized")
        self.bias = c.add("bias")
        self.cols = c

    def feature_names(self) -> list[str]:
        return self.cols.names

    def candidates(self, phrase, children, wc: WorldContext):
        n = wc.n
        S = len(self.cols.names)
        np_mask = np.zeros(n, dtype=bool)
        pp_mask = np.zeros(n, dtype=bool)
        child_obj = np.zeros(n, dtype=bool)
        child_beh = np.zeros((NB, n), dtype=bool)
        reg_rel: list[int] = []
        reg_obj: list[int] = []
        child_regions: set[Symbol] = set()
        idx = wc.index
        for kp, g in children:
            for s in g:
                k = s[0]
                if k == "object":
                    i = idx.get(s[1])
                    if i is None:
                        continue
                    child_obj[i] = True
                    if kp.label == "PP":
                        pp_mask[i] = True
                    else:
                        np_mask[i] = True
                elif k == "region":
                    i = idx.get(s[2])
                    if i is not None:
                        child_regions.add(s)
                        reg_rel.append(RI[s[1]])
                        reg_obj.append(i)
                elif k in BI:
                    i = idx.get(s[1])
                    if i is not None:
                        child_beh[BI[k], i] = True
                        child_obj[i] = True
        # region candidates: every relation around every object a child grounds
        cobj = np.flatnonzero(child_obj)
        m = len(cobj)
        nreg = NR * m
        total = n + nreg + NB * n
        U = np.zeros((total, S), dtype=np.float32)
        U[:, self.bias] = 1
        # objects
        o = slice(0, n)
        U[o, self.k_obj] = 1
        U[o, self.o_cls : self.o_cls + NC] = wc.onehot
        tok, head = _lex(phrase)
        U[o, self.o_lex] = wc.onehot @ tok.astype(np.float32)
        if head >= 0:
            U[o, self.o_head] = wc.cls == head
        U[o, self.o_np] = np_mask
        U[o, self.o_pp] = pp_mask
        if reg_rel:
            sat = wc.R[np.array(reg_rel), :, np.array(reg_obj)].any(axis=0)
            U[o, self.o_sat] = sat
            U[o, self.o_np_sat] = sat & np_mask
        U[o, self.o_pred] = wc.pred
        # regions
        cands: list[Symbol] = list(wc.obj_syms)
        if m:
            r = slice(n, n + nreg)
            U[r, self.k_reg] = 1
            rel_idx = np.repeat(np.arange(NR), m)
            U[np.arange(n, n + nreg), self.g_rel + rel_idx] = 1
            cont = np.tile(wc.container[cobj], NR)
            U[np.arange(n, n + nreg)[cont], (self.g_rel_cont + rel_idx)[cont]] = 1
            U[r, self.g_obj] = 1
            ids = wc.ids
            regs = [("region", RELATIONS[ri], ids[j]) for ri in range(NR) for j in cobj]
            if child_regions:
                U[r, self.g_child] = [s in child_regions for s in regs]
            cands += regs
        # behaviors
        b0 = n + nreg
        U[b0:, self.k_beh] = 1
        rows_b = np.arange(b0, total)
        U[rows_b, self.b_type + wc.beh_type_idx] = 1
        tgt = np.tile(child_obj, NB)
        U[b0:, self.b_tgt] = tgt
        U[b0:, self.b_child] = child_beh.ravel()
        rank = np.full(n, 2)
        if len(cobj):
            order = cobj[np.argsort(wc.dist[cobj], kind="stable")]
            rank[order[0]] = 0
            if len(order) > 1:
                rank[order[1]] = 1
        rank = np.where(child_obj, rank, 2)
        U[rows_b, self.b_rank + np.tile(rank, NB)] = 1
        U[b0:, self.b_pred] = wc.pred_b
        U[b0:, self.b_tgt_pred] = tgt * wc.pred_b
        cands += wc.beh_syms
        return cands, U
