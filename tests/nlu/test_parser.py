from toolkit.nlu.parser import Parser


def test_paper_commands_and_attachment(grounder):
    p = grounder.parser
    assert p.parse("retrieve the ball inside the box").tree.bracketed() == (
        "(S (VP (VB retrieve) (NP (NP (DT the) (NN ball)) (PP (IN inside) (NP (DT the) (NN box))))))"
    )
    assert p.parse("go to the crackers box").tree.bracketed() == "(S (VP (VB go) (PP (TO to) (NP (DT the) (NNS crackers) (NN box)))))"
    # "verb X inside Y" is one NP (the grammar has no VP -> VB NP PP)
    t = p.parse("fetch the mug on the table").tree
    assert [c.label for c in t.at("0.0").phrases] == ["NP"]


def test_unknown_words_and_determinism(base_entries):
    p = Parser.induce(e.tree for e in base_entries)
    r = p.parse("grab the zorblax on the table")
    assert r.unknown == ("zorblax",) and not r.fallback
    assert r.tree.at("0.0.1.0").words[-1].text == "zorblax"
    again = Parser.induce(e.tree for e in base_entries)
    assert again.productions == p.productions
    assert again.parse("grab the zorblax on the table").tree == r.tree


def test_save_load(tmp_path, base_entries):
    p = Parser.induce(e.tree for e in base_entries[:40])
    p.save(tmp_path / "parser.json", {"corpus_version": "x"})
    q = Parser.load(tmp_path / "parser.json")
    assert q.parse("go to the box").tree == p.parse("go to the box").tree
