"""Issue 13, "loses data" (items 1-7): no writer deletes or overwrites what it did not write, and an
interrupted or crashed write leaves the old version. Each test fails on the code before the fix."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest
from reliability_helpers import cli, one_line_error

from toolkit.atomic import recover
from toolkit.errors import OutputError


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def _sha(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


REC = ("sim", "record", "--world", "indoor-controlled", "--duration", "0.3", "--width", "64", "--height", "48", "--quiet")


# 1 ---------------------------------------------------------------------------------------------
def test_sim_record_never_empties_a_users_folder(capsys, tmp_path):
    user = tmp_path / "userdir"
    user.mkdir()
    (user / "thesis.txt").write_text("x")
    rc, _out, err = cli(capsys, *REC, "--out", user)
    one_line_error(rc, err, "already exists", "--force")
    rc, _out, err = cli(capsys, *REC, "--out", user, "--force")  # --force replaces recordings only
    one_line_error(rc, err, "not a ROS 2 bag folder")
    assert (user / "thesis.txt").read_text() == "x"


def test_sim_record_force_replaces_a_ros2_bag_whole(capsys, tmp_path):
    bag = tmp_path / "r2"
    assert cli(capsys, *REC, "--out", bag)[0] == 0
    first = sorted(p.name for p in bag.iterdir())
    assert cli(capsys, *REC, "--out", bag, "--force", "--seed", "3")[0] == 0
    assert sorted(p.name for p in bag.iterdir()) == first == ["metadata.yaml", "r2.mcap"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


# 2 ---------------------------------------------------------------------------------------------
def test_sim_record_does_not_overwrite_a_file_without_force(capsys, tmp_path):
    bag = tmp_path / "existing.bag"
    bag.write_bytes(b"precious")
    rc, _out, err = cli(capsys, *REC, "--out", bag)
    one_line_error(rc, err, "already exists")
    assert bag.read_bytes() == b"precious"
    assert cli(capsys, *REC, "--out", bag, "--force")[0] == 0
    assert bag.read_bytes()[:13] == b"#ROSBAG V2.0\n"


# 3 ---------------------------------------------------------------------------------------------
SOURCE = """@k kitchen
b001 @k r:ball_1 | retrieve the ball inside the box
b002 @k p:crackers_box_1 | pick up the crackers box inside the box
"""


def test_corpus_build_removes_only_files_it_wrote(capsys, tmp_path):
    src = tmp_path / "src.txt"
    src.write_text(SOURCE)
    out = tmp_path / "corpus"
    out.mkdir()
    (out / "notes.json").write_text('{"mine": true}')
    assert cli(capsys, "corpus", "build", "--source", src, "--out", out)[0] == 0
    assert sorted(p.name for p in out.glob("*.json")) == ["b001.json", "b002.json", "notes.json"]
    src.write_text(SOURCE.rsplit("\n", 2)[0] + "\n")  # b002 is gone from the source
    rc, text, _err = cli(capsys, "corpus", "build", "--source", src, "--out", out)
    assert rc == 0 and "removed 1" in text
    assert sorted(p.name for p in out.glob("*.json")) == ["b001.json", "notes.json"]


def test_corpus_writers_refuse_a_changed_file_they_did_not_write(capsys, tmp_path):
    """An annotator's edit of an imported instruction is not replaced by a second import, an augment or
    a build into the same folder without --force; what they wrote themselves they replace."""
    src = tmp_path / "src.txt"
    src.write_text(SOURCE)
    out = tmp_path / "corpus"
    out.mkdir()
    (out / "b002.json").write_text('{"edited": "by hand"}')
    rc, _text, err = cli(capsys, "corpus", "build", "--source", src, "--out", out)
    assert rc == 2 and "b002.json" in err and "--force" in err and "Traceback" not in err
    assert (out / "b002.json").read_text() == '{"edited": "by hand"}' and not (out / "b001.json").exists()
    assert cli(capsys, "corpus", "build", "--source", src, "--out", out, "--force")[0] == 0
    assert cli(capsys, "corpus", "build", "--source", src, "--out", out)[0] == 0  # its own files now
    aug = tmp_path / "aug"
    assert cli(capsys, "corpus", "augment", "--corpus", out, "--out", aug, "--per-entry", "1")[0] == 0
    assert cli(capsys, "corpus", "augment", "--corpus", out, "--out", aug, "--per-entry", "1", "--seed", "3")[0] == 0
    victim = sorted(aug.glob("*.json"))[0]
    victim.write_text('{"edited": "by hand"}')
    (aug / ".aptk-outputs").unlink()  # no record of what wrote the folder: every changed file is someone's
    rc, _text, err = cli(capsys, "corpus", "augment", "--corpus", out, "--out", aug, "--per-entry", "1")
    assert rc == 2 and victim.name in err and victim.read_text() == '{"edited": "by hand"}'


# 4 ---------------------------------------------------------------------------------------------
def test_rerun_recording_of_a_failed_run_keeps_the_old_file(tmp_path):
    pytest.importorskip("rerun")
    from toolkit.viz.rerun_log import RerunRecording

    path = tmp_path / "out.rrd"
    path.write_bytes(b"the good recording")
    with pytest.raises(RuntimeError):
        rec = RerunRecording(path, force=True)
        try:
            rec.run("ap").log_text(0.0, "half a run")
            raise RuntimeError("the run fails")
        finally:
            rec.close()
    assert path.read_bytes() == b"the good recording"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.rrd"]
    with pytest.raises(OutputError, match="already exists; pass --force"):
        RerunRecording(path)
    rec = RerunRecording(path, force=True)
    rec.run("ap").log_text(0.0, "a whole run")
    rec.close()
    assert path.read_bytes()[:4] != b"the " and sorted(p.name for p in tmp_path.iterdir()) == ["out.rrd"]


# 5 ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("flag", ["--json", "--rerun"])
def test_output_paths_are_checked_before_the_run(capsys, tmp_path, monkeypatch, flag):
    import toolkit.replay.closed_loop as cl

    def never(*a, **k):
        raise AssertionError("the run started although its output cannot be written")

    monkeypatch.setattr(cl, "run_closed_loop", never)
    folder = tmp_path / "a_folder"
    folder.mkdir()
    rc, _out, err = cli(capsys, "run", "--mode", "ap", "--quiet", flag, folder)
    one_line_error(rc, err, "is a folder")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    rc, _out, err = cli(capsys, "run", "--mode", "ap", "--quiet", flag, blocker / "out.x")
    one_line_error(rc, err, "is a file, not a folder")


# 6 ---------------------------------------------------------------------------------------------
def _fake_training(monkeypatch, stop_after: int | None):
    """train_model replaced by the shipped models (a real save path, no minutes of training);
    with ``stop_after``, the run is interrupted after that many models."""
    import toolkit.nlu.train as tr
    from toolkit.nlu.models import DEFAULT_DIR, load_model

    calls = []

    def fake(name, data, **kw):
        if stop_after is not None and len(calls) >= stop_after:
            raise KeyboardInterrupt
        calls.append(name)
        model, meta = load_model(name, DEFAULT_DIR)
        return model, {"fake": True}

    monkeypatch.setattr(tr, "train_model", fake)
    return tr


def _base_entries():
    from toolkit.nlu.models import default_corpus_entries

    return default_corpus_entries()[:5]


def test_interrupted_training_leaves_the_old_models_whole(tmp_path, monkeypatch):
    from toolkit.nlu.models import load_model

    out = tmp_path / "nlu"
    tr = _fake_training(monkeypatch, None)
    tr.train_all(_base_entries(), out, per_entry=0, quiet=True)
    before = {p.name: _sha(p) for p in out.iterdir()}
    assert {"perception.json", "perception.safetensors", "parser.json"} <= set(before)
    tr = _fake_training(monkeypatch, 1)
    with pytest.raises(KeyboardInterrupt):
        tr.train_all(_base_entries(), out, per_entry=0, quiet=True)
    assert {p.name: _sha(p) for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nlu"]  # no half-written temporary left
    load_model("perception", out)


def test_model_folder_with_user_files_is_refused(tmp_path, monkeypatch):
    from toolkit.errors import OutputError

    out = tmp_path / "nlu"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    tr = _fake_training(monkeypatch, None)
    with pytest.raises(OutputError, match="not models"):
        tr.train_all(_base_entries(), out, per_entry=0, quiet=True)
    assert (out / "notes.txt").read_text() == "mine"


def test_results_pair_written_whole(tmp_path, monkeypatch):
    import pyarrow.parquet as pq

    from toolkit.replay import results
    from toolkit.replay.metrics import TABLE1_KEYS

    run = {"mode": "ap", "table1": {k: 1.0 for k in TABLE1_KEYS}}
    j, p = results.write_results(tmp_path / "r.json", [run], command="first")
    old = (_sha(j), _sha(p))

    def broken(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pq, "write_table", broken)
    from toolkit.errors import OutputError

    with pytest.raises(OutputError, match="No space left"):
        results.write_results(tmp_path / "r.json", [run], command="second")
    assert (_sha(j), _sha(p)) == old  # neither half of the pair was replaced
    assert sorted(x.name for x in tmp_path.iterdir()) == ["r.json", "r.parquet"]


# 7 ---------------------------------------------------------------------------------------------
def test_crash_between_the_two_renames_recovers_the_old_dataset(dataset, tmp_path, logs):
    from toolkit.errors import IngestError
    from toolkit.ingest.core import IngestOptions, ingest

    import shutil

    ds = tmp_path / "ds"
    shutil.copytree(dataset, ds)
    want = _sha(ds / "frames.parquet")
    # what a process killed between os.replace(ds, old) and os.replace(tmp, ds) leaves behind
    old = tmp_path / f".ds.old-{_dead_pid()}"
    os.replace(ds, old)
    (tmp_path / f".ds.partial-{_dead_pid()}").mkdir()
    with pytest.raises(IngestError, match="already exists"):  # the old dataset is back, so no --force: refused
        ingest([logs["ros1"]], ds, IngestOptions(quiet=True, workers=1))
    assert _sha(ds / "frames.parquet") == want
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]


def test_recover_leaves_a_live_writers_temporaries(tmp_path):
    live = tmp_path / f".x.tmp-{os.getpid()}-abc"
    live.write_text("being written")
    dead = tmp_path / f".x.tmp-{_dead_pid()}-abc"
    dead.write_text("left by a SIGKILL")
    recover(tmp_path / "x")
    assert live.exists() and not dead.exists()


# minor -----------------------------------------------------------------------------------------
def test_sigkilled_sim_record_temporary_is_cleaned_by_the_next(capsys, tmp_path):
    left = tmp_path / f".run.bag.tmp-{_dead_pid()}-xyz"
    left.write_bytes(b"half a bag")
    assert cli(capsys, *REC, "--out", tmp_path / "run.bag")[0] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.bag"]


def test_symlinked_out_with_force_leaves_no_old_copy(dataset, tmp_path, logs):
    import shutil

    from toolkit.ingest.core import IngestOptions, ingest

    real = tmp_path / "real"
    shutil.copytree(dataset, real)
    link = tmp_path / "link"
    link.symlink_to(real)
    ingest([logs["ros1"]], link, IngestOptions(quiet=True, workers=1, force=True))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]
    assert (link / "frames.parquet").is_file()


def test_mcap_recordings_have_normal_permissions(logs):
    mask = os.umask(0)
    os.umask(mask)
    assert logs["mcap"].stat().st_mode & 0o777 == 0o666 & ~mask == logs["ros1"].stat().st_mode & 0o777
