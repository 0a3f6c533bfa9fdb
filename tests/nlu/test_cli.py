import json

from toolkit.cli import main


def test_infer_json_shape(capsys):
    assert main(["nlu", "infer", "retrieve the ball inside the box", "--world", "kitchen", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["text"] == "retrieve the ball inside the box"
    assert d["parse"].startswith("(S ")
    assert d["perception"]["detectors"] == ["ball", "box"] and 0 < d["perception"]["probability"] <= 1
    assert {"kind": "relation", "relation": "inside", "subject": "ball", "reference": "box"} in d["annotations"]
    assert {"kind": "exists", "class": "ball"} in d["annotations"]
    assert d["behavior"]["type"] == "retrieve" and d["behavior"]["target"] == "ball_1"
    assert 0 < d["behavior"]["probability"] <= 1


def test_infer_without_world_has_no_behavior_and_tree_input(capsys):
    assert main(["nlu", "infer", "--tree", "(S (VP (VB go) (PP (TO to) (NP (DT the) (NN cone)))))", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert "behavior" not in d and d["perception"]["detectors"] == ["cone"]


def test_parse_prints_tree(capsys):
    assert main(["parse", "pick up the crackers box inside the box"]) == 0
    out = capsys.readouterr().out.strip()
    assert out == "(S (VP (VB pick) (PRT (RP up)) (NP (NP (DT the) (NNS crackers) (NN box)) (PP (IN inside) (NP (DT the) (NN box))))))"


def test_user_errors_are_messages_not_tracebacks(capsys, tmp_path):
    assert main(["nlu", "infer", "go to the box", "--models", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("aptk: error: no trained perception model") and "Traceback" not in err
    assert main(["nlu", "infer", "--tree", "(S (VP (VB go)"]) == 2
    assert "unbalanced" in capsys.readouterr().err
    assert main(["nlu", "infer", "go to the box", "--world", "no-such-world"]) == 2
    assert "no world 'no-such-world'" in capsys.readouterr().err
    assert main(["corpus", "validate", str(tmp_path)]) == 2
    assert "no *.json" in capsys.readouterr().err


def test_unknown_words_warn_but_answer(capsys):
    assert main(["nlu", "infer", "fetch the flibber near the table", "--world", "kitchen"]) == 0
    cap = capsys.readouterr()
    assert "flibber" in cap.err and "behavior:" in cap.out


def test_corpus_augment_writes_variants(tmp_path, capsys):
    assert main(["corpus", "augment", "--out", str(tmp_path / "aug"), "--per-entry", "1", "--seed", "2"]) == 0
    files = list((tmp_path / "aug").glob("*.json"))
    assert len(files) > 200
    assert main(["corpus", "validate", str(tmp_path / "aug")]) == 0


def test_eval_json_on_a_small_corpus(tmp_path, capsys):
    import shutil

    from toolkit.nlu.corpus import BASE_DIR

    d = tmp_path / "small"
    d.mkdir()
    for f in sorted(BASE_DIR.glob("*.json"))[:16]:
        shutil.copy(f, d / f.name)
    assert main(["nlu", "eval", "--corpus", str(d), "--folds", "2", "--augment", "1", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["folds"] == 2 and r["grouped_by"] == "base instruction"
    assert set(r["models"]) == {"perception", "annotation", "behavior"}
    for m in r["models"].values():
        assert 0.0 <= m["complete_accuracy"] <= m["root_accuracy"] <= 1.0 and m["held_out"] == 16
    assert 0.0 <= r["parser_exact_match"] <= 1.0
