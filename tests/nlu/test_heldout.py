"""The free-form held-out set: kept out of training, and the trained models meet the targets on it."""

import pytest

from toolkit.errors import CorpusError
from toolkit.nlu.heldout import HELDOUT_DIR, read_heldout


def test_training_code_refuses_the_heldout_set(tmp_path, capsys):
    from toolkit.cli import main
    from toolkit.nlu.build import read_source
    from toolkit.nlu.corpus import load_corpus

    with pytest.raises(CorpusError, match="held-out set"):
        load_corpus(HELDOUT_DIR)
    with pytest.raises(CorpusError, match="held-out set"):
        read_source(HELDOUT_DIR / "freeform.txt")
    # a copy elsewhere is still recognized by its marker
    copy = tmp_path / "copy"
    copy.mkdir()
    (copy / "freeform.txt").write_text((HELDOUT_DIR / "freeform.txt").read_text())
    with pytest.raises(CorpusError, match="held-out set"):
        load_corpus(copy)
    assert main(["nlu", "train", "--corpus", str(HELDOUT_DIR), "--out", str(tmp_path / "m")]) == 2
    assert "held-out set" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()


def test_heldout_set_is_large_and_disjoint_from_the_corpus(base_entries):
    items = read_heldout()
    assert len(items) >= 60
    texts = {e.text for e in base_entries}
    assert not texts & {" ".join(h.text.lower().replace(",", " ").split()) for h in items}


def test_trained_models_meet_the_free_form_targets(grounder):
    from toolkit.nlu.heldout import accuracy

    a = accuracy(grounder, read_heldout())
    assert a["detectors"] >= 0.95 and a["relations"] >= 0.95 and a["behavior_type"] >= 0.95, a["failures"]
    assert a["empty_answers_naming_a_class"] == 0
