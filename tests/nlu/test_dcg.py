import numpy as np
import pytest

from toolkit.errors import ModelError
from toolkit.nlu.dcg import top_sets
from toolkit.nlu.models import evaluate, load_model, save_model, train_model


def test_top_sets_best_then_flips():
    sets = top_sets([("a",), ("b",), ("c",)], np.array([0.9, 0.6, 0.1]), 3)
    assert sets[0][0] == frozenset({("a",), ("b",)})
    assert sets[1][0] == frozenset({("a",)})  # the least certain decision flipped first
    assert sets[0][1] > sets[1][1] > sets[2][1]


def test_train_save_load_infer(tmp_path, base_entries):
    from toolkit.nlu.augment import augment

    data = augment(base_entries[::3], per_entry=2, seed=0)
    for name in ("perception", "annotation"):
        model, info = train_model(name, data)
        assert info["uncovered_gold_symbols"] == 0
        assert evaluate(model, name, base_entries[::3])["root_accuracy"] > 0.9
        save_model(model, name, tmp_path, {"corpus_version": "test", "command": "pytest"})
        again, meta = load_model(name, tmp_path)
        assert meta["corpus_version"] == "test" and meta["command"] == "pytest"
        e = base_entries[0]
        a, b = model.infer(e.tree, None)["0"][0], again.infer(e.tree, None)["0"][0]
        assert a.grounding == b.grounding and np.allclose(a.probs, b.probs, atol=1e-5)


def test_load_errors(tmp_path):
    with pytest.raises(ModelError, match="no trained perception model"):
        load_model("perception", tmp_path)
    (tmp_path / "perception.json").write_text("{}")
    (tmp_path / "perception.safetensors").write_bytes(b"junk")
    with pytest.raises(ModelError, match="cannot read"):
        load_model("perception", tmp_path)


def test_committed_models_record_provenance():
    for name in ("perception", "annotation", "behavior"):
        _m, meta = load_model(name)
        assert meta["corpus_version"] and meta["command"].startswith("aptk nlu train")
        assert meta["training"]["uncovered_gold_symbols"] == 0


def test_committed_models_match_the_committed_corpus(base_entries):
    from toolkit.nlu.models import corpus_version

    v = corpus_version(base_entries)
    for name in ("perception", "annotation", "behavior"):
        assert load_model(name)[1]["corpus_version"] == v, "corpus changed: retrain with 'aptk nlu train'"
