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


# ---- training ----------------------------------------------------------------------------------

@dataclass
class TrainingSet:
    phrase_feats: list[list[str]]  # per phrase instance
    rows: list  # per phrase instance: (n_candidates, S) symbol features, a scipy CSR matrix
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
            truth = gold.get(path, frozenset())
            ts.missing += len(truth - set(cands))
            feats = phrase_features(p)
            # kept sparse: a phrase has hundreds of candidates with a few features each
            U = csr_matrix(np.asarray(U, dtype=np.float32))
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
    from scipy.sparse import csr_matrix, vstack

    vocab = sorted({f for fs in ts.phrase_feats for f in fs})
    pidx = {f: i for i, f in enumerate(vocab)}
    S = len(space.feature_names())
    # deduplicate identical phrase instances (augmented variants repeat many) into weights
    groups: dict[tuple, int] = {}
    keep: list[int] = []
    weight: list[float] = []
    for i, (fs, U, y) in enumerate(zip(ts.phrase_feats, ts.rows, ts.labels)):
        key = (tuple(sorted(fs)), U.shape, U.indptr.tobytes(), U.indices.tobytes(), U.data.tobytes(), y.tobytes())
        j = groups.get(key)
        wi = ts.weights[i] if ts.weights else 1.0
        if j is None:
            groups[key] = len(keep)
            keep.append(i)
            weight.append(wi)
        else:
            weight[j] += wi
    nph = len(keep)
    ind_r, ind_c = [], []
    for r, i in enumerate(keep):
        for f in set(ts.phrase_feats[i]):
            ind_r.append(r)
            ind_c.append(pidx[f])
    Phi = csr_matrix((np.ones(len(ind_r)), (ind_r, ind_c)), shape=(nph, len(vocab)))
    U_all = [ts.rows[i] for i in keep]
    sizes = np.array([u.shape[0] for u in U_all])
    ph_of_row = np.repeat(np.arange(nph), sizes)
    U_cat = vstack(U_all, format="csr") if U_all else csr_matrix((0, S), dtype=np.float32)
    U_cat.sum_duplicates()
    coo = U_cat.tocoo()
    nz = coo.data != 0
    rr, cc = coo.row[nz].astype(np.int64), coo.col[nz].astype(np.int64)
    vals = coo.data[nz].astype(np.float64)
    y = np.concatenate([ts.labels[i] for i in keep]) if keep else np.zeros(0)
    w_row = np.repeat(np.asarray(weight), sizes)
    nrows = len(y)
    P = len(vocab)

    W, res_nit, res_fun = _lbfgs(Phi, ph_of_row[rr], rr, cc, vals, y, w_row, nph, nrows, P, S, l2, max_iter)
    info = {
        "phrase_instances": len(ts.phrase_feats), "unique_phrase_instances": nph, "examples": int(nrows),
        "phrase_features": P, "symbol_features": S, "iterations": int(res_nit), "loss": float(res_fun),
        "l2": l2, "uncovered_gold_symbols": ts.missing,
    }
    return LogLinearModel(space, vocab, W), info


def _lbfgs(Phi, ph_nz, rr, cc, vals, y, w_row, nph, nrows, P, S, l2, max_iter) -> tuple[np.ndarray, int, float]:
    """Minimize the weighted logistic loss + L2 with torch's L-BFGS (strong Wolfe line search) on one
    thread: at this size, BLAS threads on a shared machine only slow each other down."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        Phi_t = torch.from_numpy(Phi.toarray())
        flat = torch.from_numpy(ph_nz * S + cc)
        rows = torch.from_numpy(rr)
        v = torch.from_numpy(vals)
        yt = torch.from_numpy(y)
        wt = torch.from_numpy(w_row)
        W = torch.zeros((P, S), dtype=torch.float64, requires_grad=True)
        opt = torch.optim.LBFGS([W], lr=1.0, max_iter=max_iter, history_size=20, tolerance_grad=1e-6,
                                tolerance_change=1e-7, line_search_fn="strong_wolfe")
        state = {"loss": 0.0}

        def closure():
            opt.zero_grad()
            V = (Phi_t @ W).reshape(-1)
            z = torch.zeros(nrows, dtype=torch.float64).index_add_(0, rows, v * V[flat])
            loss = (wt * (torch.nn.functional.softplus(z) - yt * z)).sum() + 0.5 * l2 * (W * W).sum()
            loss.backward()
            state["loss"] = float(loss.detach())
            return loss

        opt.step(closure)
        nit = opt.state[opt.param_groups[0]["params"][0]].get("n_iter", 0)
        return W.detach().numpy().copy(), int(nit), state["loss"]
    finally:
        torch.set_num_threads(threads)


def set_log_prob(probs: np.ndarray, mask: np.ndarray) -> float:
    p = np.clip(probs, 1e-12, 1 - 1e-12)
    return float(np.where(mask, np.log(p), np.log(1 - p)).sum())


def geometric_mean(ps: Sequence[float]) -> float:
    return math.exp(sum(math.log(max(p, 1e-12)) for p in ps) / len(ps)) if ps else 1.0
