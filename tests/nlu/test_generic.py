"""The generic (h2sl) symbol space's sparse features and the training objective over shared base rows."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import csr_matrix

from toolkit.nlu.dcg import Rows, _Objective, _softplus
from toolkit.nlu.h2sl import import_dir

from .generic_reference import dense_rows


def _phrases(es, space, limit=None):
    n = 0
    for e in es:
        ctx = space.context(e)
        for path, p in e.tree.postorder():
            children = [(e.tree.at(k), e.groundings.get(k, {}).get("symbols", frozenset()))
                        for k in p.child_paths(path)]
            yield p, children, ctx
            n += 1
            if limit and n >= limit:
                return


@pytest.mark.parametrize("corpus", ["example", "manipulation"])
def test_sparse_rows_equal_the_per_candidate_features(corpus, h2sl_dir, h2sl_manipulation_dir):
    from toolkit.nlu.generic import GenericSpace

    es = import_dir(h2sl_dir if corpus == "example" else h2sl_manipulation_dir)
    space = GenericSpace()
    space.learn(es)
    checked = 0
    # a sample spread over the corpus's worlds
    for p, children, ctx in _phrases(es[::3] if corpus == "example" else es[::27], space):
        cands, U = space.candidates(p, children, ctx)
        assert isinstance(U, Rows) and U.shape == (len(cands), len(space.names))
        assert U.base.multiply(U.own[: U.base.shape[0]]).nnz == 0  # base and own entries never overlap
        np.testing.assert_array_equal(U.toarray(), dense_rows(space, cands, p, children, ctx))
        u = np.random.default_rng(checked).normal(size=len(space.names))
        np.testing.assert_allclose(U @ u, U.toarray() @ u)
        checked += 1
    assert checked > 40


def _dense_loss(phis, bases, owns, labels, weights, W, l2):
    loss, grad = 0.5 * l2 * (W * W).sum(), l2 * W
    for phi, base, own, y, w in zip(phis, bases, owns, labels, weights):
        U = own.toarray()
        if base is not None:
            U[: base.shape[0]] += base.toarray()
        v = phi @ W
        z = U @ v
        loss += (w * (_softplus(z) - y * z)).sum()
        grad = grad + np.outer(phi, U.T @ (w * (1 / (1 + np.exp(-z)) - y)))
    return loss, grad


def test_objective_over_shared_rows_equals_the_dense_loss_and_its_gradient():
    rng = np.random.default_rng(0)
    P, S = 7, 11

    def binary(n, density):
        return csr_matrix((rng.random((n, S)) < density).astype(float))

    world = [binary(6, 0.3), binary(9, 0.3)]
    bases, owns, labels, feats, weights = [], [], [], [], []
    for i in range(14):
        b = world[i % 2] if i % 5 else None  # some instances without shared rows (the fixed spaces)
        nb = b.shape[0] if b is not None else 0
        n = nb + int(rng.integers(0, 3))  # composed candidates beyond the base
        own = binary(n, 0.05 if b is not None else 0.3)
        own.data[:] = 1.0
        bases.append(b)
        owns.append(own)
        labels.append((rng.random(n) < 0.3).astype(float))
        feats.append([f"f{j}" for j in sorted(rng.choice(P, size=3, replace=False))])
        weights.append(float(rng.choice([1.0, 0.3])))
    # a repeated instance: its rows must count twice
    bases.append(bases[1]), owns.append(owns[1]), labels.append(labels[1]), feats.append(feats[1]), weights.append(1.0)
    # rows whose own entries overlap no base column would be the space's contract; here random overlap is fine
    pidx = {f"f{j}": j for j in range(P)}
    rows = [Rows(b, o) for b, o in zip(bases, owns)]
    obj = _Objective.build(feats, rows, labels, weights, pidx, S, 0.1)
    W = rng.normal(size=(P, S)) * 0.5
    phis = [np.isin(np.arange(P), [pidx[f] for f in fs]).astype(float) for fs in feats]
    want_loss, want_grad = _dense_loss(phis, bases, owns, labels, weights, W, 0.1)
    loss, grad = obj(W)
    assert loss == pytest.approx(want_loss, rel=1e-10)
    np.testing.assert_allclose(grad, want_grad, rtol=1e-9, atol=1e-12)
    # weights outside the support (a phrase feature never beside a symbol feature) have zero data gradient
    off = np.setdiff1d(np.arange(P * S), obj.support)
    np.testing.assert_allclose((want_grad - 0.1 * W).ravel()[off], 0.0, atol=1e-12)


def test_composed_candidates_keep_not_applicable_and_the_robot(h2sl_dir):
    """"approach the second nearest chair": the constraint's payload is the robot (no phrase names it)
    and its reference relation "na", though the child grounds to the relation "near"."""
    from toolkit.nlu.generic import GenericSpace

    es = import_dir(h2sl_dir)
    space = GenericSpace()
    space.learn(es)
    e = next(x for x in es if x.text == "approach the second nearest chair")
    children = [(e.tree.at("0.1"), e.groundings["0.1"]["symbols"])]
    cands, _U = space.candidates(e.tree, children, space.context(e))
    gold = e.groundings["0"]["symbols"]
    assert gold <= set(cands)


def test_the_annotation_check_knows_every_word_the_builder_reads(base_entries):
    """Every bundled instruction was made by the corpus builder, so the check knows all its words
    (request wording, relative clauses, coordination included) and checks its target."""
    from toolkit.annotate.check import builder_words, validate_doc
    from toolkit.nlu import lexicon

    assert builder_words() == lexicon.builder_vocabulary()
    assert {"could", "you", "please", "that", "which", "'s", "lying", "and"} <= builder_words()
    for e in base_entries:
        assert {w.text for w in e.tree.leaves()} <= builder_words(), e.id
    e = next(x for x in base_entries if {"could", "that"} <= {w.text for w in x.tree.leaves()})
    _entry, errors, warnings = validate_doc(e.to_json())
    assert errors == [] and warnings == [], (e.text, errors, warnings)
