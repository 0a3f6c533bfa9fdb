import pytest

from toolkit.errors import CorpusError
from toolkit.nlu.h2sl import export_dir, import_dir, read_h2sl
from toolkit.nlu.validate import validate_corpus


def test_import_reads_all_examples(h2sl_dir):
    es = import_dir(h2sl_dir)
    assert len(es) == 34
    e = next(x for x in es if x.id == "example_0030")
    assert e.text == "walk to the left of the sofa"
    assert e.tree.label == "VP"
    assert ("constraint", "inside", "o0", "o1", "left") in e.groundings["0"]["symbols"]
    assert ("region", "left", "o1") in e.groundings["0.1"]["symbols"]
    assert {o["type"] for o in e.context.objects} == {"robot", "couch", "table", "chair"}


def test_round_trip_and_validate(h2sl_dir, tmp_path):
    from toolkit.nlu.corpus import save_corpus

    es = import_dir(h2sl_dir)
    export_dir(es, tmp_path / "xml")
    again = import_dir(tmp_path / "xml")
    assert [(e.id, e.text, e.tree, e.groundings, e.context) for e in es] == [(e.id, e.text, e.tree, e.groundings, e.context) for e in again]
    save_corpus(es, tmp_path / "ours")
    assert validate_corpus(tmp_path / "ours")["errors"] == []


def test_a_second_import_or_export_keeps_an_edited_file_unless_forced(h2sl_dir, tmp_path, capsys):
    from toolkit.cli import main

    ours, xml = tmp_path / "ours", tmp_path / "xml"
    assert main(["corpus", "import-h2sl", str(h2sl_dir), "--out", str(ours)]) == 0
    assert main(["corpus", "import-h2sl", str(h2sl_dir), "--out", str(ours)]) == 0  # its own files
    assert main(["corpus", "export-h2sl", str(ours), "--out", str(xml)]) == 0
    assert main(["corpus", "export-h2sl", str(ours), "--out", str(xml)]) == 0
    edited = ours / "example_0030.json"
    mine = edited.read_text().replace("walk to the left of the sofa", "walk to the left of the couch")
    edited.write_text(mine)
    (ours / ".aptk-outputs").unlink()  # the record lost: a changed file is then someone's
    capsys.readouterr()
    assert main(["corpus", "import-h2sl", str(h2sl_dir), "--out", str(ours)]) == 2
    assert "example_0030.json" in capsys.readouterr().err and edited.read_text() == mine
    assert main(["corpus", "import-h2sl", str(h2sl_dir), "--out", str(ours), "--force"]) == 0
    assert "the sofa" in edited.read_text()
    (xml / "example_0001.xml").write_text("<mine/>")
    (xml / ".aptk-outputs").unlink()
    assert main(["corpus", "export-h2sl", str(ours), "--out", str(xml)]) == 2
    assert (xml / "example_0001.xml").read_text() == "<mine/>"


def test_unsupported_symbol_names_file_and_element(tmp_path):
    p = tmp_path / "bad.xml"
    p.write_text('<?xml version="1.0"?><root><instruction text="go to the box"/><world time="0">'
                 '<object id="o0" object_type="robot" position="0,0,0"/></world>'
                 '<VP><grounding_set><gizmo number="2"/></grounding_set><VB text="go" order="0"/></VP></root>')
    with pytest.raises(CorpusError, match=r"bad.xml: <VP> at phrase 0: element <gizmo> .* does not support"):
        read_h2sl(p)


def test_generic_mode_learns_the_examples(h2sl_dir):
    from toolkit.nlu.models import evaluate, train_model

    es = import_dir(h2sl_dir)  # all 34: the model fits its own training data exactly
    model, info = train_model("symbols", es)
    assert info["uncovered_gold_symbols"] == 0
    r = evaluate(model, "symbols", es)
    assert r["root_accuracy"] == 1.0 and r["complete_accuracy"] == 1.0


def test_manipulation_corpus_imports_whole_and_round_trips(h2sl_manipulation_dir, tmp_path):
    from toolkit.nlu.h2sl import KINDS

    es = import_dir(h2sl_manipulation_dir)
    assert len(es) == 134  # 136 files: the feature set and the symbol dictionary are not examples
    kinds = {s[0] for e in es for g in e.groundings.values() for s in g["symbols"]}
    assert {"container", "container_type", "number", "object_color", "region_container", "abstract_container",
            "region_abstract_container", "object_property", "index", "spatial_relation", "object_type"} <= kinds
    assert kinds <= set(KINDS)
    e = next(x for x in es if x.id == "example_0001")
    assert e.text == "middle block of the row of five blocks on the right"
    row = [s for s in e.groundings["0.1"]["symbols"] if s[0] == "container"]
    assert row and row[0][1] == "row" and len(row[0][2].split("+")) == 5
    export_dir(es, tmp_path / "xml")
    again = import_dir(tmp_path / "xml")
    assert [(x.id, x.text, x.tree, x.groundings, x.context) for x in es] == [(x.id, x.text, x.tree, x.groundings, x.context) for x in again]
    # region_container keeps its container as a child element, as h2sl writes it
    xml = (tmp_path / "xml" / "example_0001.xml").read_text()
    assert "object_ids=" in xml


def test_nested_and_alias_forms(tmp_path):
    p = tmp_path / "n.xml"
    p.write_text('<?xml version="1.0"?><root><instruction text="the block on the right of the row"/><world time="0">'
                 '<object id="a" object_type="block" position="0,0,0"/><object id="b" object_type="block" position="0,1,0"/></world>'
                 '<NP><grounding_set><region_container region_container_type="right"><container container_type="row" object_ids="b,a"/>'
                 '</region_container><object_color object_color="na"/><rule_number number="2"/></grounding_set><NN text="block" order="0"/></NP></root>')
    e = read_h2sl(p)
    assert e.groundings["0"]["symbols"] == {("region_container", "right", "row", "a+b"), ("object_color", "na"), ("rule_number", "2")}


def test_generic_candidates_cover_the_manipulation_corpus(h2sl_manipulation_dir):
    from toolkit.nlu.generic import GenericSpace
    from toolkit.nlu.models import items_for

    es = import_dir(h2sl_manipulation_dir)
    space = GenericSpace()
    space.learn(es)
    assert space.kinds["container"][1] == "objs" and space.kinds["region_container"][2] == "objs"
    total = covered = 0
    for tree, gold, ctx in items_for("symbols", es[:12], space):
        for path, p in tree.postorder():
            children = [(tree.at(k), gold.get(k, frozenset())) for k in p.child_paths(path)]
            cands, U = space.candidates(p, children, ctx)
            assert U.shape == (len(cands), len(space.feature_names())) and len(set(cands)) == len(cands)
            truth = gold.get(path, frozenset())
            total += len(truth)
            covered += len(truth & set(cands))
    assert covered / total >= 0.97, (covered, total)


@pytest.mark.slow
def test_generic_mode_trains_on_the_manipulation_corpus(h2sl_manipulation_dir):
    from toolkit.nlu.models import evaluate, train_model

    es = import_dir(h2sl_manipulation_dir)[:20]
    model, info = train_model("symbols", es)
    assert info["uncovered_gold_symbols"] <= 0.02 * sum(len(g["symbols"]) for e in es for g in e.groundings.values())
    r = evaluate(model, "symbols", es)
    assert r["n"] == 20 and 0.0 <= r["complete_accuracy"] <= r["root_accuracy"] <= 1.0
