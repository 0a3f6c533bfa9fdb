"""Outputs that already exist are refused without --force: the files of ``aptk run/replay --json/--rerun``,
``perception eval --save``, and the output folders of ``aptk demo`` and ``aptk live demo``, which
replace only what an aptk command wrote there (``.aptk-outputs.json``). Each check happens before any work."""

from __future__ import annotations

import json

import pytest
from reliability_helpers import cli, one_line_error

from toolkit.errors import OutputError
from toolkit.output_folder import LIST_NAME, OutputFolder


class Started(Exception):
    """Raised by a stand-in for the first step of real work: the checks let the command through."""


def _started(*_a, **_k):
    raise Started


# -- the folder rule ----------------------------------------------------------------------------
def test_a_folder_command_replaces_its_own_outputs_and_nothing_it_did_not_write(tmp_path):
    out = tmp_path / "demo"
    f = OutputFolder(out, ["results.json", "dataset"], command="aptk demo")  # a new folder is made
    (out / "results.json").write_text("run 1")
    f.wrote("results.json")
    assert json.loads((out / LIST_NAME).read_text())["written"] == ["results.json"]
    OutputFolder(out, ["results.json", "dataset"], command="aptk demo")  # the next run may replace it

    (out / "dataset").mkdir()  # made by someone else under a name the command writes
    (out / "notes.txt").write_text("mine")  # a name the command never writes: no concern of it
    with pytest.raises(OutputError, match=r"holds dataset, which no aptk command wrote there.*--force"):
        OutputFolder(out, ["results.json", "dataset"], command="aptk demo")
    OutputFolder(out, ["results.json", "dataset"], command="aptk demo", force=True)
    assert (out / "notes.txt").read_text() == "mine" and (out / "results.json").read_text() == "run 1"


def test_a_damaged_list_owns_nothing(tmp_path):
    (tmp_path / "results.json").write_text("{}")
    for damaged in ("{not json", '{"written": "results.json"}', '{"written": [1]}', "[]"):
        (tmp_path / LIST_NAME).write_text(damaged)
        with pytest.raises(OutputError, match="results.json"):
            OutputFolder(tmp_path, ["results.json"], command="aptk demo")


def test_a_file_given_as_the_folder_is_refused(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(OutputError, match="exists and is not a folder"):
        OutputFolder(f, ["results.json"], command="aptk demo")


# -- aptk demo and aptk live demo ---------------------------------------------------------------
@pytest.mark.parametrize("argv", [("demo", "--quiet"), ("live", "demo", "--mode", "ap")])
def test_a_demo_refuses_a_users_file_of_its_output_names_before_any_work(capsys, tmp_path, argv):
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.json").write_text("the user's results")
    rc, _o, err = cli(capsys, *argv, "--out", out)
    one_line_error(rc, err, "results.json", "--force")
    assert (out / "results.json").read_text() == "the user's results"
    assert sorted(p.name for p in out.iterdir()) == ["results.json"]  # nothing recorded, ingested or started


def test_aptk_demo_goes_on_into_its_own_folder_and_with_force(capsys, tmp_path, monkeypatch):
    import toolkit.ingest.core as ingest_core
    from toolkit.replay.demo import OUTPUTS, SAMPLE_LOG

    if not SAMPLE_LOG.is_file():
        pytest.skip(f"{SAMPLE_LOG} is absent (an installed wheel): the demo would record a log first")
    monkeypatch.setattr(ingest_core, "ingest", _started)  # the demo's first step after the checks
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.json").write_text("{}")
    with pytest.raises(Started):
        cli(capsys, "demo", "--quiet", "--out", out, "--force")
    (out / LIST_NAME).write_text(json.dumps({"command": "aptk demo", "written": list(OUTPUTS)}))
    with pytest.raises(Started):
        cli(capsys, "demo", "--quiet", "--out", out)


# -- single files ------------------------------------------------------------------------------
@pytest.mark.parametrize("flag", ["--json", "--rerun"])
def test_run_refuses_an_existing_result_file_unless_forced(capsys, tmp_path, monkeypatch, flag):
    import toolkit.replay.closed_loop as cl

    monkeypatch.setattr(cl, "run_closed_loop", _started)
    old = tmp_path / ("r.json" if flag == "--json" else "r.rrd")
    old.write_text("an earlier result")
    rc, _o, err = cli(capsys, "run", "--mode", "ap", "--quiet", flag, old)
    one_line_error(rc, err, "already exists", "--force")
    assert old.read_text() == "an earlier result"
    with pytest.raises(Started):
        cli(capsys, "run", "--mode", "ap", "--quiet", flag, old, "--force")


def test_run_refuses_an_existing_parquet_beside_the_json(capsys, tmp_path, monkeypatch):
    import toolkit.replay.closed_loop as cl

    monkeypatch.setattr(cl, "run_closed_loop", _started)
    (tmp_path / "r.parquet").write_text("a user's table")
    rc, _o, err = cli(capsys, "run", "--mode", "ap", "--quiet", "--json", tmp_path / "r.json")
    one_line_error(rc, err, "r.parquet", "--force")


def test_perception_eval_save_is_checked_before_the_evaluation(capsys, tmp_path, monkeypatch):
    import toolkit.perception.bank as bank

    monkeypatch.setattr(bank.DetectorBank, "load", staticmethod(_started))
    old = tmp_path / "eval.json"
    old.write_text("last week's figures")
    rc, _o, err = cli(capsys, "perception", "eval", "--smoke", "--save", old)
    one_line_error(rc, err, "--save", "already exists", "--force")
    assert old.read_text() == "last week's figures"
    with pytest.raises(Started):
        cli(capsys, "perception", "eval", "--smoke", "--save", old, "--force")
