"""Issue 13, "tracebacks instead of one message and exit 2": each input now gets one line
``aptk: error: ...`` (or ``invalid: ...`` from validate) and a non-zero exit, no traceback."""

from __future__ import annotations

import errno
import json

import pytest
from reliability_helpers import cli, one_line_error


def _truncate(p, keep=0.5):
    data = p.read_bytes()
    p.write_bytes(data[: int(len(data) * keep)])


@pytest.mark.parametrize("cmd", [("dataset", "info"), ("dataset", "validate"), ("replay",)])
def test_truncated_frames_parquet(capsys, ds_copy, cmd):
    _truncate(ds_copy / "frames.parquet")
    rc, out, err = cli(capsys, *cmd, ds_copy, *(("--quiet",) if cmd == ("replay",) else ()))
    if cmd[-1] == "validate":
        assert rc == 1 and "frames.parquet: not a readable Parquet file" in out and not err
    else:
        one_line_error(rc, err, "frames.parquet", "not a readable Parquet file")


@pytest.mark.parametrize("info", ["[1, 2]", None])
@pytest.mark.parametrize("cmd", [("dataset", "info"), ("dataset", "validate")])
def test_info_json_of_the_wrong_shape(capsys, ds_copy, info, cmd):
    p = ds_copy / "meta" / "info.json"
    if info is None:  # a wrongly typed field
        d = json.loads(p.read_text())
        d["streams"] = 5
        info = json.dumps(d)
    p.write_text(info)
    rc, out, err = cli(capsys, *cmd, ds_copy)
    if cmd[-1] == "validate":
        assert rc == 1 and "info.json" in out and not err
    else:
        one_line_error(rc, err, "info.json")


def test_truncated_rgb_parquet(capsys, ds_copy):
    from toolkit.dataset import Dataset
    from toolkit.errors import DatasetError

    _truncate(ds_copy / "data" / "rgb.parquet")
    with pytest.raises(DatasetError, match="rgb.parquet: not a readable Parquet file"):
        next(Dataset.open(ds_copy).frames())
    rc, out, _err = cli(capsys, "dataset", "validate", ds_copy)
    assert rc == 1 and "rgb.parquet: not a readable Parquet file" in out


@pytest.mark.parametrize("text", ['{"format": "aptk-pcfg/1", "produc', "[1]", '{"format": "aptk-pcfg/1", "productions": [[1]]}'])
def test_damaged_parser_json(tmp_path, text):
    from toolkit.errors import ModelError
    from toolkit.nlu.parser import Parser

    (tmp_path / "parser.json").write_text(text)
    with pytest.raises(ModelError, match="parser.json"):
        Parser.load(tmp_path / "parser.json")


def _outputs(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    folder = tmp_path / "a_folder"
    folder.mkdir(exist_ok=True)
    return {"under a file": (blocker / "out", "is a file, not a folder"), "a folder": (folder, "folder"),
            "read-only": ("/proc/aptk-out", "cannot write")}


@pytest.mark.parametrize("where", ["under a file", "a folder", "read-only"])
def test_bad_output_paths(capsys, tmp_path, logs, dataset, where):
    out, needle = _outputs(tmp_path)[where]
    cases = [
        ("sim", "world", "--seed", "1", "--out", out),
        ("sim", "render", "--pose", "1,4,0", "--out", out),
        ("sim", "record", "--duration", "0.2", "--width", "64", "--height", "48", "--quiet", "--out", out),
        ("run", "--mode", "ap", "--quiet", "--json", out),
        ("replay", dataset, "--quiet", "--rerun", out),
    ]
    if where != "a folder":  # a folder is a valid --out for ingest (it must be empty or a dataset)
        cases.append(("ingest", logs["ros1"], "--quiet", "--out", out))
    for argv in cases:
        rc, _o, err = cli(capsys, *argv)
        if where == "a folder" and argv[:2] == ("sim", "record"):
            one_line_error(rc, err, "exists")
        else:
            one_line_error(rc, err)
            assert needle in err or "cannot" in err or "exists" in err, (argv, err)


def test_full_disk_is_one_line(capsys, tmp_path, monkeypatch):
    import toolkit.atomic as atomic

    def full(self, data):
        raise OSError(errno.ENOSPC, "No space left on device", str(self))

    monkeypatch.setattr(atomic.Path, "write_bytes", full)
    rc, _out, err = cli(capsys, "sim", "world", "--seed", "1", "--out", tmp_path / "w.yaml")
    one_line_error(rc, err, "No space left", "w.yaml")
    assert list(tmp_path.iterdir()) == []


def test_cli_edge_turns_a_file_system_oserror_into_one_line(capsys, monkeypatch):
    import toolkit.sim.cli as simcli

    def boom(args):
        raise OSError(errno.EROFS, "Read-only file system", "/mnt/ro/out.yaml")

    monkeypatch.setattr(simcli, "_worlds", boom)
    rc, _out, err = cli(capsys, "sim", "worlds")
    one_line_error(rc, err, "read-only", "/mnt/ro/out.yaml")


def test_config_with_a_wrongly_typed_value(capsys, tmp_path, monkeypatch):
    import toolkit.replay.closed_loop as cl

    monkeypatch.setattr(cl, "run_closed_loop", lambda *a, **k: pytest.fail("the run started with a bad config"))
    (tmp_path / "c.toml").write_text('max_cycles = "x"\n')
    rc, _out, err = cli(capsys, "run", "--config", tmp_path / "c.toml", "--quiet")
    one_line_error(rc, err, "max_cycles")


def test_corpus_validate_on_a_missing_path(capsys, tmp_path):
    rc, _out, err = cli(capsys, "corpus", "validate", tmp_path / "nope")
    one_line_error(rc, err, "no such")


def test_sim_record_out_dot(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, _out, err = cli(capsys, "sim", "record", "--out", ".", "--duration", "0.2", "--quiet")
    one_line_error(rc, err, "already exists")
