"""The Distributed Correspondence Graph engine (Howard, Tellex and Roy): a log-linear factor per phrase and
candidate symbol, inference bottom-up through the tree with a beam over grounding sets, training by
maximum likelihood with L2 (L-BFGS) on examples scraped from annotated trees.

A factor's score is ``phi(phrase) . W . f(symbol, children's groundings, world)``: ``phi`` holds the
phrase's indicator features (type, words, bigrams, child types) and ``f`` a symbol space's feature
vector for each candidate (identity and properties, matches with the children's groundings, spatial
relations). The product form means one phrase's candidates are scored in a single matrix-vector product,
and ``phi . W`` is computed once per phrase and reused across worlds.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any, Protocol, Sequence

import numpy as np

from .symbols import Symbol
from .tree import Phrase

Grounding = frozenset  # a phrase's set of symbols


def phrase_features(p: Phrase) -> list[str]:
    """Indicator features of a phrase itself: its type, its own words, bigrams and child phrase types."""
    kids = [c.label for c in p.phrases]
    f = ["bias", f"pt={p.label}", f"kids={p.label}>{'_'.join(kids)}"]
    ws = p.words
    for w in ws:
        f += [f"w={w.text}", f"pw={w.pos}:{w.text}", f"ptw={p.label}:{w.text}", f"ppos={p.label}:{w.pos}"]
    for a, b in zip(ws, ws[1:]):
        f.append(f"bg={a.text}_{b.text}")
    for k in kids:
        f.append(f"kid={p.label}>{k}")
    return f


class SymbolSpace(Protocol):
    """What a model grounds to: the candidates of a phrase and their feature vectors."""

    name: str

    def feature_names(self) -> list[str]: ...

    def candidates(self, phrase: Phrase, children: Sequence[tuple[Phrase, Grounding]], ctx: Any) -> tuple[list[Symbol], np.ndarray]: ...


@dataclass
class PhraseResult:
    grounding: Grounding
    score: float  # log-probability of the whole subtree's grounding sets
    candidates: list[Symbol]
    probs: np.ndarray
    children: tuple[int, ...] = ()  # chosen beam entry of each child


class LogLinearModel:
    """Weights ``W`` (phrase features x symbol features) over a symbol space."""

    def __init__(self, space: SymbolSpace, phrase_vocab: list[str], W: np.ndarray) -> None:
        self.space = space
        self.phrase_vocab = list(phrase_vocab)
        self.pindex = {f: i for i, f in enumerate(self.phrase_vocab)}
        self.W = np.ascontiguousarray(W, dtype=np.float64)

    def phrase_vector(self, p: Phrase) -> np.ndarray:
        """``phi . W`` for a phrase: one weight per symbol feature (unknown phrase features drop out)."""
        idx = [self.pindex[f] for f in phrase_features(p) if f in self.pindex]
        return self.W[idx].sum(axis=0)

    def known_fraction(self, p: Phrase) -> float:
        ws = p.words
        if not ws:
            return 1.0
        return sum(f"w={w.text}" in self.pindex for w in ws) / len(ws)

    def infer(self, tree: Phrase, ctx: Any, *, beam: int = 1, uvec: dict[str, np.ndarray] | None = None) -> dict[str, list[PhraseResult]]:
        """Bottom-up beam search; returns per phrase path its beam (best first)."""
        out: dict[str, list[PhraseResult]] = {}
        for path, p in tree.postorder():
            u = uvec[path] if uvec is not None and path in uvec else self.phrase_vector(p)
            kid_paths = p.child_paths(path)
            kid_phr = [tree.at(k) for k in kid_paths]
            combos = itertools.product(*[range(len(out[k])) for k in kid_paths]) if kid_paths else [()]
            entries: list[PhraseResult] = []
            for combo in itertools.islice(combos, beam * beam if beam > 1 else 1):
                children = [(kp, out[k][c].grounding) for kp, k, c in zip(kid_phr, kid_paths, combo)]
                base = sum(out[k][c].score for k, c in zip(kid_paths, combo))
                cands, U = self.space.candidates(p, children, ctx)
                probs = _sigmoid(U @ u) if len(cands) else np.zeros(0)
                for g, s in top_sets(cands, probs, beam):
                    entries.append(PhraseResult(g, base + s, cands, probs, tuple(combo)))
            entries.sort(key=lambda e: -e.score)
            out[path] = entries[:beam]
        return out


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-np.clip(z, -40, 40)))


def top_sets(cands: list[Symbol], probs: np.ndarray, k: int) -> list[tuple[Grounding, float]]:
    """The k most probable grounding sets under independent correspondences (best, then single flips)."""
    if len(cands) == 0:
        return [(frozenset(), 0.0)]
    p = np.clip(probs, 1e-12, 1 - 1e-12)
    on = p > 0.5
    best = float(np.where(on, np.log(p), np.log(1 - p)).sum())
    out = [(frozenset([cands[i] for i in np.flatnonzero(on)]), best)]
    if k > 1:
        cost = np.abs(np.log(p) - np.log(1 - p))
        for i in np.argsort(cost)[: k - 1]:
            flip = on.copy()
            flip[i] = ~flip[i]
            out.append((frozenset(c for c, b in zip(cands, flip) if b), best - float(cost[i])))
    return out


class Rows:
    """A phrase's candidate feature rows (binary): ``base``, a world's rows shared by every phrase over it
    (the first ``base.shape[0]`` candidates), plus ``own``, the entries this phrase switches on (and whole
    rows for candidates beyond the base). Both scipy CSR; their columns never overlap."""

    __slots__ = ("base", "own")

    def __init__(self, base, own) -> None:
        self.base = base
        self.own = own

    @property
    def shape(self) -> tuple[int, int]:
        return self.own.shape

    def __matmul__(self, u: np.ndarray) -> np.ndarray:
        z = np.asarray(self.own @ u, dtype=np.float64)
        if self.base is not None and self.base.shape[0]:
            z[: self.base.shape[0]] += self.base @ u
        return z

    def toarray(self) -> np.ndarray:
        d = self.own.toarray()
        if self.base is not None:
            d[: self.base.shape[0]] += self.base.toarray()
        return d


# ---- training ----------------------------------------------------------------------------------

@dataclass
class TrainingSet:
    phrase_feats: list[list[str]]  # per phrase instance
    rows: list[Rows]  # per phrase instance: its candidates' symbol features
    labels: list[np.ndarray]  # per phrase instance: (n_candidates,) 0/1
    weights: list[float] = field(default_factory=list)
    missing: int = 0  # gold symbols the space did not propose (a coverage check)


LEXICAL_PREFIXES = ("w=", "pw=", "ptw=", "bg=")


def unknown_words_view(feats: list[str]) -> list[str]:
    """A phrase's features as if none of its words were known: what is left is its structure."""
    return [f for f in feats if not f.startswith(LEXICAL_PREFIXES)]


def scrape(space: SymbolSpace, items: Sequence[tuple[Phrase, dict[str, Grounding], Any]], *, unknown_weight: float = 0.0) -> TrainingSet:
    """One example per phrase and candidate, conditioned on the children's true groundings.

    With ``unknown_weight`` > 0 every phrase instance is also added, at that weight, without its word
    features ("word dropout"), so the model learns what the structure alone implies and unknown words
    degrade an answer gracefully instead of erasing it."""
    from scipy.sparse import csr_matrix

    ts = TrainingSet([], [], [])
    for tree, gold, ctx in items:
        for path, p in tree.postorder():
            children = [(tree.at(k), gold.get(k, frozenset())) for k in p.child_paths(path)]
            cands, U = space.candidates(p, children, ctx)
            if not isinstance(U, Rows):  # kept sparse: a phrase has many candidates with a few features each
                U = Rows(None, csr_matrix(np.asarray(U, dtype=np.float64)))
            truth = gold.get(path, frozenset())
            ts.missing += len(truth - set(cands))
            feats = phrase_features(p)
            y = np.array([c in truth for c in cands], dtype=np.float64)
            ts.phrase_feats.append(feats)
            ts.rows.append(U)
            ts.labels.append(y)
            ts.weights.append(1.0)
            if unknown_weight > 0 and p.words:
                ts.phrase_feats.append(unknown_words_view(feats))
                ts.rows.append(U)
                ts.labels.append(y)
                ts.weights.append(unknown_weight)
    return ts


def fit(space: SymbolSpace, ts: TrainingSet, *, l2: float = 0.1, max_iter: int = 300) -> tuple[LogLinearModel, dict]:
    """Maximum likelihood with an L2 penalty by L-BFGS over the product-form weights."""
    vocab = sorted({f for fs in ts.phrase_feats for f in fs})
    pidx = {f: i for i, f in enumerate(vocab)}
    S = len(space.feature_names())
    # deduplicate identical phrase instances (augmented variants repeat many) into weights
    groups: dict[tuple, int] = {}
    keep: list[int] = []
    weight: list[float] = []
    for i, (fs, U, y) in enumerate(zip(ts.phrase_feats, ts.rows, ts.labels)):
        o = U.own
        key = (tuple(sorted(fs)), id(U.base) if U.base is not None else None, o.shape,
               o.indptr.tobytes(), o.indices.tobytes(), o.data.tobytes(), y.tobytes())
        j = groups.get(key)
        wi = ts.weights[i] if ts.weights else 1.0
        if j is None:
            groups[key] = len(keep)
            keep.append(i)
            weight.append(wi)
        else:
            weight[j] += wi
    data = _Objective.build([ts.phrase_feats[i] for i in keep], [ts.rows[i] for i in keep],
                            [ts.labels[i] for i in keep], weight, pidx, S, l2)
    W, res_nit, res_fun = _lbfgs(data, len(vocab), S, max_iter)
    info = {
        "phrase_instances": len(ts.phrase_feats), "unique_phrase_instances": len(keep), "examples": data.examples,
        "phrase_features": len(vocab), "symbol_features": S, "iterations": int(res_nit), "loss": float(res_fun),
        "l2": l2, "uncovered_gold_symbols": ts.missing,
    }
    return LogLinearModel(space, vocab, W), info


def _softplus(z: np.ndarray) -> np.ndarray:
    return np.maximum(z, 0.0) + np.log1p(np.exp(-np.abs(z)))


class _Objective:
    """The weighted logistic loss + L2 over every (phrase instance, candidate) and its gradient, laid
    out so that no row is built per instance and candidate where phrases share a world's base rows.

    An instance's score for candidate r is ``U[r] . V[m]`` with ``V = Phi @ W`` (``m``: its phrase
    features, deduplicated). Base rows contribute ``Zb = base @ V[m].T`` once per (world, phrase
    features) pair; a base row the instance adds nothing to is exactly that score, so all such rows of
    all instances collapse onto ``Zb`` with summed weights ("plain"). The other rows ("rich": the
    instance's own entries, composed candidates, spaces without shared bases) are summed per entry."""

    @classmethod
    def build(cls, feats, rows: list[Rows], labels, weights, pidx: dict[str, int], S: int, l2: float) -> "_Objective":
        from scipy.sparse import csr_matrix

        self = cls()
        self.S, self.l2 = S, l2
        phis: dict[tuple, int] = {}
        inst_m = [phis.setdefault(tuple(sorted({pidx[f] for f in fs})), len(phis)) for fs in feats]
        pr = [m for key, m in phis.items() for _ in key]
        pc = [c for key in phis for c in key]
        self.Phi = csr_matrix((np.ones(len(pc)), (pr, pc)), shape=(len(phis), len(pidx)))
        self.PhiT = self.Phi.T.tocsr()
        self.M = len(phis)
        bases: dict[int, int] = {}
        self.bases: list = []
        for U in rows:
            if U.base is not None and id(U.base) not in bases:
                bases[id(U.base)] = len(self.bases)
                self.bases.append(U.base)
        used: list[set[int]] = [set() for _ in self.bases]
        for U, m in zip(rows, inst_m):
            if U.base is not None:
                used[bases[id(U.base)]].add(m)
        self.base_m = [np.array(sorted(u), dtype=np.int64) for u in used]
        col_of = [{m: j for j, m in enumerate(ms)} for ms in self.base_m]
        sizes = [b.shape[0] * len(ms) for b, ms in zip(self.bases, self.base_m)]
        self.zb_off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        nzb = int(self.zb_off[-1])
        wt = np.zeros(nzb)
        wp = np.zeros(nzb)
        rb_g, rb_f, own_g, own_f, own_v, rich_y, rich_w = [], [], [], [], [], [], []
        R = 0
        examples = 0
        for U, y, w, m in zip(rows, labels, weights, inst_m):
            n = U.shape[0]
            examples += n
            counts = np.diff(U.own.indptr)
            nb = 0
            if U.base is not None:
                b = bases[id(U.base)]
                nb = U.base.shape[0]
                flat = self.zb_off[b] + np.arange(nb) * len(self.base_m[b]) + col_of[b][m]
                plain = counts[:nb] == 0
                wt[flat[plain]] += w  # one instance's rows are distinct entries
                wp[flat[plain]] += w * y[:nb][plain]
            rich = np.flatnonzero((counts > 0) | (np.arange(n) >= nb))
            g = np.full(n, -1, dtype=np.int64)
            g[rich] = R + np.arange(len(rich))
            if nb:
                rb = rich[rich < nb]
                rb_g.append(g[rb])
                rb_f.append(flat[rb])
            r_of = np.repeat(np.arange(n), counts)
            own_g.append(g[r_of])
            own_f.append(m * S + U.own.indices.astype(np.int64))
            own_v.append(U.own.data.astype(np.float64))
            rich_y.append(y[rich])
            rich_w.append(np.full(len(rich), w))
            R += len(rich)

        def cat(parts, dtype):
            return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype)

        self.wt, self.wp = wt, wp
        self.rb_g, self.rb_f = cat(rb_g, np.int64), cat(rb_f, np.int64)
        self.own_g, self.own_f, self.own_v = cat(own_g, np.int64), cat(own_f, np.int64), cat(own_v, np.float64)
        self.y, self.w = cat(rich_y, np.float64), cat(rich_w, np.float64)
        if len(self.own_v) and np.all(self.own_v == 1.0):
            self.own_v = None  # binary features (the generic space's): no products needed
        idx = np.int32 if max(R, self.M * S, nzb) < 2**31 else np.int64
        self.rb_g, self.rb_f = self.rb_g.astype(idx), self.rb_f.astype(idx)
        self.own_g, self.own_f = self.own_g.astype(idx), self.own_f.astype(idx)
        self.R = R
        self.examples = examples
        self.basesT = [b.T.tocsr() for b in self.bases]
        # the weights that can move: a phrase feature and a symbol feature that occur together in some
        # row (every other weight's gradient is its L2 term alone, so it stays at its start, zero)
        cooc = np.bincount(self.own_f, minlength=self.M * S).reshape(self.M, S).astype(np.float64)
        for b, bT in enumerate(self.basesT):
            cooc[self.base_m[b]] += np.asarray(bT.sum(axis=1)).ravel()
        self.support = np.flatnonzero(np.asarray(self.PhiT @ cooc).ravel() > 0)
        return self

    def __call__(self, W: np.ndarray) -> tuple[float, np.ndarray]:
        S, M = self.S, self.M
        V = np.asarray(self.Phi @ W)
        Zb = np.empty(int(self.zb_off[-1]))
        for b, base in enumerate(self.bases):
            ms = self.base_m[b]
            Zb[self.zb_off[b]:self.zb_off[b + 1]] = np.asarray(base @ V[ms].T).ravel()
        vals = V.ravel()[self.own_f]
        z = np.bincount(self.own_g, weights=vals if self.own_v is None else vals * self.own_v, minlength=self.R)
        if len(self.rb_g):
            z[self.rb_g] += Zb[self.rb_f]
        loss = float((self.wt * _softplus(Zb) - self.wp * Zb).sum() + (self.w * (_softplus(z) - self.y * z)).sum())
        loss += 0.5 * self.l2 * float((W * W).sum())
        dz = self.w * (_sigmoid(z) - self.y)
        dZb = self.wt * _sigmoid(Zb) - self.wp
        if len(self.rb_g):
            dZb += np.bincount(self.rb_f, weights=dz[self.rb_g], minlength=len(Zb))
        dzo = dz[self.own_g]
        dzo = dzo if self.own_v is None else dzo * self.own_v
        dV = np.bincount(self.own_f, weights=dzo, minlength=M * S).reshape(M, S)
        for b, bT in enumerate(self.basesT):
            ms = self.base_m[b]
            dV[ms] += np.asarray(bT @ dZb[self.zb_off[b]:self.zb_off[b + 1]].reshape(-1, len(ms))).T
        grad = np.asarray(self.PhiT @ dV) + self.l2 * W
        return loss, grad


def _lbfgs(objective: _Objective, P: int, S: int, max_iter: int) -> tuple[np.ndarray, int, float]:
    """Minimize the objective with torch's L-BFGS (strong Wolfe line search), the loss and its gradient
    computed by ``objective`` in numpy; one thread: at this size, BLAS threads on a shared machine only
    slow each other down."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    supp = objective.support
    dense = np.zeros(P * S)
    try:
        W = torch.zeros(len(supp), dtype=torch.float64)
        opt = torch.optim.LBFGS([W], lr=1.0, max_iter=max_iter, history_size=20, tolerance_grad=1e-6,
                                tolerance_change=1e-7, line_search_fn="strong_wolfe")
        state = {"loss": 0.0}

        def closure():
            dense[supp] = W.numpy()
            loss, grad = objective(dense.reshape(P, S))
            W.grad = torch.from_numpy(np.ascontiguousarray(grad.ravel()[supp]))
            state["loss"] = loss
            return loss

        opt.step(closure)
        nit = opt.state[opt.param_groups[0]["params"][0]].get("n_iter", 0)
        dense[supp] = W.numpy()
        return dense.reshape(P, S), int(nit), state["loss"]
    finally:
        torch.set_num_threads(threads)


def set_log_prob(probs: np.ndarray, mask: np.ndarray) -> float:
    p = np.clip(probs, 1e-12, 1 - 1e-12)
    return float(np.where(mask, np.log(p), np.log(1 - p)).sum())


def geometric_mean(ps: Sequence[float]) -> float:
    return math.exp(sum(math.log(max(p, 1e-12)) for p in ps) / len(ps)) if ps else 1.0
