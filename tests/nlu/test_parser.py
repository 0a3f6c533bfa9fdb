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


def test_unknown_words_bounded_work(grounder):
    import time

    p = grounder.parser
    worst = 0.0
    texts = [
        "retrieve the " + " ".join(f"blorf{i}" for i in range(30)) + " ball inside the box",
        " ".join(f"zq{i}" for i in range(50)),
        " ".join(["get the ball inside the box near the chair"] * 5) + " and",
    ]
    for t in texts:
        assert len(t.split()) <= 50
        t0 = time.perf_counter()
        p.parse(t)
        worst = max(worst, time.perf_counter() - t0)
    assert worst < 1.0, worst


def test_absurd_input_is_a_message(capsys):
    import pytest

    from toolkit.cli import main
    from toolkit.errors import ParseError
    from toolkit.nlu.parser import MAX_WORDS, Parser

    text = " ".join(["grab the ball"] * 2000)
    with pytest.raises(ParseError, match=f"at most {MAX_WORDS}"):
        Parser.load(REPO_PARSER).parse(text)
    assert main(["parse", text]) == 2
    err = capsys.readouterr().err
    assert err.startswith("aptk: error: instruction of 6000 words") and "Traceback" not in err and err.count("\n") == 1


def test_inflections_and_clitics(grounder):
    r = grounder.parser.parse("grabbing the balls that's inside the boxes")
    assert ("grabbing", "grab") in r.lemmas and ("boxes", "box") in r.lemmas
    assert "'s" in [w.text for w in r.tree.leaves()]


def test_chunk_backoff_keeps_words_in_order():
    from toolkit.nlu.build import tokenize
    from toolkit.nlu.chunk import chunk

    words = tokenize("hey robot, I'd really love it if you got me the shiny ball sitting over there in the blue box!")
    t = chunk(words)
    assert [w.text for w in t.leaves()] == words
    pp = [ph for _p, ph in t.walk() if ph.label == "PP"]
    assert pp and [w.text for w in pp[0].words][-1] == "in"


REPO_PARSER = __import__("pathlib").Path(__file__).resolve().parents[2] / "models" / "nlu" / "parser.json"
