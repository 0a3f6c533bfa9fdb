import json
import shutil

import pytest

from toolkit.classes import CLASS_NAMES, RELATIONS
from toolkit.errors import CorpusError
from toolkit.nlu.build import bracket, read_source
from toolkit.nlu.corpus import BASE_DIR, CORPUS_DIR, load_corpus
from toolkit.nlu.validate import validate_corpus

PAPER = ["retrieve the ball inside the box", "pick up the crackers box inside the box", "go to the crackers box"]


def test_committed_corpus_validates_and_covers_the_issue(base_entries):
    rep = validate_corpus()
    assert rep["errors"] == []
    assert rep["files"] >= 115
    assert rep["summary"]["classes"] == f"{len(CLASS_NAMES)}/{len(CLASS_NAMES)}"
    assert rep["summary"]["relations"] == f"{len(RELATIONS)}/{len(RELATIONS)}"
    texts = {e.text for e in base_entries}
    assert all(p in texts for p in PAPER)
    verbs = {e.tree.leaves()[0].text for e in base_entries} | {e.tree.leaves()[1].text for e in base_entries}
    assert {"retrieve", "get", "fetch", "bring", "pick", "grab", "go", "drive", "navigate", "move", "approach"} <= verbs


def test_committed_files_are_what_the_source_builds(base_entries):
    built = {e.id: e.to_json() for e in read_source(CORPUS_DIR / "source" / "base.txt")}
    committed = {e.id: e.to_json() for e in base_entries}
    assert built.keys() == committed.keys()
    for k in built:
        built[k].pop("origin"), committed[k].pop("origin")
    assert built == committed


def test_source_check_rejects_a_wrong_target(tmp_path):
    src = tmp_path / "s.txt"
    src.write_text("@k kitchen\nx1 @k r:ball_2 | retrieve the ball inside the box\n")
    with pytest.raises(CorpusError, match=r"s.txt:2: behavior target 'ball_2' is not what the words describe"):
        read_source(src)
    src.write_text("@k kitchen\nx1 @k n:box_3 | go to the box\n")
    with pytest.raises(CorpusError, match="not the nearest"):
        read_source(src)


def test_bracketing_conventions():
    t = bracket("go to the left of the chair")
    assert t.bracketed() == "(S (VP (VB go) (PP (TO to) (DT the) (NN left) (IN of) (NP (DT the) (NN chair)))))"
    t = bracket("please pick the mug up")
    assert t.bracketed() == "(S (INTJ (UH please)) (VP (VB pick) (NP (DT the) (NN mug)) (PRT (RP up))))"


def test_validate_names_file_and_field(tmp_path):
    d = tmp_path / "c"
    d.mkdir()
    shutil.copy(BASE_DIR / "b001.json", d / "b001.json")
    bad = json.loads((BASE_DIR / "b002.json").read_text())
    bad["groundings"]["0"]["perception"] = ["ball"]  # disagrees with the annotation layer
    bad["groundings"]["0.7"] = {"perception": []}
    (d / "b002.json").write_text(json.dumps(bad))
    worse = json.loads((BASE_DIR / "b003.json").read_text())
    worse["tree"] = "(S (VP (VB go)"
    (d / "b003.json").write_text(json.dumps(worse))
    rep = validate_corpus(d)
    text = "\n".join(rep["errors"])
    assert "b002.json: field 'groundings.0': layers disagree" in text
    assert "b002.json: field 'groundings.0.7': no phrase at path 0.7" in text
    assert "b003.json: field 'tree'" in text and "unbalanced" in text
    assert not any("b001.json" in e for e in rep["errors"])


def test_load_corpus_errors(tmp_path):
    with pytest.raises(CorpusError, match="no corpus"):
        load_corpus(tmp_path / "missing")
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(CorpusError, match=r"x.json:1: not valid JSON"):
        load_corpus(tmp_path)
