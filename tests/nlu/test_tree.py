import pytest

from toolkit.errors import ParseError
from toolkit.nlu.tree import Phrase, Word, parse_tree

T = "(S (VP (VB pick) (PRT (RP up)) (NP (NP (DT the) (NNS crackers) (NN box)) (PP (IN inside) (NP (DT the) (NN box))))))"


def test_round_trip_and_paths():
    t = parse_tree(T)
    assert t.bracketed() == T
    assert t.text() == "pick up the crackers box inside the box"
    paths = [p for p, _ in t.walk()]
    assert paths == ["0", "0.0", "0.0.1", "0.0.2", "0.0.2.0", "0.0.2.1", "0.0.2.1.1"]
    assert t.at("0.0.2.1").label == "PP" and t.at("0.0.2.1").words == (Word("IN", "inside"),)
    assert [p for p, _ in t.postorder()][-1] == "0"


@pytest.mark.parametrize("bad,msg", [
    ("(S (VP (VB go)", "unbalanced"),
    ("(S (VP (VB go))) (X y)", "after the end"),
    ("", "empty"),
    ("(NN box)", "root must be a phrase"),
    ("(S ())", "label"),
])
def test_malformed_trees_name_the_problem(bad, msg):
    with pytest.raises(ParseError, match=msg):
        parse_tree(bad, "here")


def test_words_lowercased():
    t = parse_tree("(S (VP (VB Go) (PP (TO to) (NP (DT the) (NN Box)))))")
    assert isinstance(t, Phrase) and t.text() == "go to the box"
