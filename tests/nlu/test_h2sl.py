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


def test_unsupported_symbol_names_file_and_element(tmp_path):
    p = tmp_path / "bad.xml"
    p.write_text('<?xml version="1.0"?><root><instruction text="go to the box"/><world time="0">'
                 '<object id="o0" object_type="robot" position="0,0,0"/></world>'
                 '<VP><grounding_set><abstract_container number="2"/></grounding_set><VB text="go" order="0"/></VP></root>')
    with pytest.raises(CorpusError, match=r"bad.xml: <VP> at phrase 0: element <abstract_container> .* does not support"):
        read_h2sl(p)


def test_generic_mode_learns_the_examples(h2sl_dir):
    from toolkit.nlu.models import evaluate, train_model

    es = import_dir(h2sl_dir)[:14]
    model, info = train_model("symbols", es)
    assert info["uncovered_gold_symbols"] == 0
    assert evaluate(model, "symbols", es)["root_accuracy"] == 1.0
