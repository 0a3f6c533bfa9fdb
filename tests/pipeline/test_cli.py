"""The commands: `aptk run` end to end with the shipped models, and clear errors without tracebacks."""

import json
from pathlib import Path

import pytest

from toolkit.cli import main

REPO = Path(__file__).resolve().parents[2]
HAVE_MODELS = (REPO / "models" / "detectors" / "bank.yaml").is_file() and (REPO / "models" / "nlu" / "behavior.json").is_file()


def test_help_lists_the_pipeline_commands(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for cmd in ("run", "replay", "compare", "demo"):
        assert cmd in out


def test_user_errors_are_one_line_messages(tmp_path, capsys):
    assert main(["run", "--world", "no-such-world"]) == 2
    err = capsys.readouterr().err
    assert "no-such-world" in err and "Traceback" not in err
    assert main(["replay", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert "nothing" in err and "Traceback" not in err
    assert main(["replay", str(tmp_path), "--instruction", "retrieve the ball"]) == 2
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.slow  # two trained closed loops: 15-50 s here
@pytest.mark.skipif(not HAVE_MODELS, reason="needs the trained detector bank (models/detectors) and language models (models/nlu)")
def test_aptk_run_both_modes_writes_json_parquet_and_rrd(tmp_path, capsys):
    import pandas as pd

    from toolkit.viz.rerun_log import rrd_entities

    j = tmp_path / "indoor.json"
    rrd = tmp_path / "indoor.rrd"
    assert main(["run", "--world", "indoor-controlled", "--mode", "both", "--particles", "4", "--max-cycles", "40",
                 "--json", str(j), "--rerun", str(rrd), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "first task time (s)" in out and "AP/EP" in out
    doc = json.loads(j.read_text())
    assert [r["mode"] for r in doc["runs"]] == ["ap", "ep"]
    ap, ep = doc["runs"]
    assert ap["config"]["particles"] == 4 and ap["config"]["mode"] == "ap"
    # Task success depends on the trained detectors (bench/pipeline_closed_loop.py reports it); here the
    # run itself: AP ran the instruction's detectors, EP all of them, and both finished their protocol.
    assert ap["detectors"][0] == ["ball", "box"] and len(ep["detectors"][0]) == len(ep["detectors"][1]) > 10
    for r in (ap, ep):
        assert len(r["tasks"]) == 2 and r["counts"]["cycles"] > 0
        assert all(r["table1"][k] is not None for k in ("behavior_inference_s_per_world", "perception_loop_period_s"))
    assert ap["table1"]["total_detected_objects"] < ep["table1"]["total_detected_objects"]
    assert ap["table1"]["perception_loop_period_s"] < ep["table1"]["perception_loop_period_s"]
    assert pd.read_parquet(j.with_suffix(".parquet"))["mode"].tolist() == ["ap", "ep"]
    ents = rrd_entities(rrd)
    assert "/ap/world/objects" in ents and "/ep/world/objects" in ents and "/ap/world/truth" in ents
    assert main(["compare", str(j)]) == 0


def test_aptk_run_names_an_unknown_compute_profile(capsys):
    assert main(["run", "--world", "indoor-controlled", "--compute", "husky-2091", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "husky-2091" in err and "husky-2019" in err and "Traceback" not in err and err.count("\n") == 1
