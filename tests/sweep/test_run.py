"""Sweeps of real episodes (tiny ones: a few perception cycles per task): a broken world becomes an error
row and the sweep goes on; a SIGKILLed sweep resumes with every episode exactly once; a local pool and a
real local Ray cluster give identical rows."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import psutil
import pytest

from toolkit.cli import main
from toolkit.config import RunConfig
from toolkit.sweep import rows
from toolkit.sweep.spec import load_spec

MODELED = "compute" in {f.name for f in dataclasses.fields(RunConfig)}
CLOCK = "compute: husky-2019, " if MODELED else ""


def write_spec(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "spec.yaml"
    p.write_text(body)
    return p


def test_broken_world_is_an_error_row_and_the_sweep_goes_on(tmp_path, capsys):
    text = (Path(__file__).resolve().parents[2] / "toolkit/sim/worlds/indoor-controlled.yaml").read_text()
    (tmp_path / "broken.yaml").write_text(
        text.replace("robot_start: {x: 1.0, y: 4.0, yaw: 0.0}", "robot_start: {x: 1.0}")
    )
    spec = write_spec(
        tmp_path,
        f"closed_loop:\n  worlds: [broken.yaml, outdoor-exploratory]\nmodes: [ap]\nconfig: {{{CLOCK}max_cycles: 1}}\n",
    )
    out = tmp_path / "sw"
    rc = main(["sweep", "run", str(spec), "--out", str(out), "--workers", "1", "--quiet"])
    printed = capsys.readouterr().out
    assert rc == 1
    df = pd.read_parquet(out / rows.RESULTS)
    assert len(df) == 2
    bad = df[df["source"].str.endswith("broken.yaml")].iloc[0]
    good = df[df["source"] == "outdoor-exploratory"].iloc[0]
    assert bad["error_type"] == "WorldSpecError" and "broken.yaml:" in bad["error"] and "robot_start" in bad["error"]
    assert pd.isna(good["error"]) and good["cycles"] >= 1, good["error"]
    log = out / bad["log"]
    assert "Traceback" in log.read_text() and "WorldSpecError" in log.read_text()
    assert "1 episode(s) of this sweep failed" in printed and str(log) in printed
    # the report's rerun command: the good episode alone, here, behaves as its row
    assert main(["sweep", "episode", str(out), good["key"][:8]]) == 0
    assert "behaves as the sweep's row" in capsys.readouterr().out
    assert main(["sweep", "episode", str(out), "ffffffffffff"]) == 2
    assert "no episode with key" in capsys.readouterr().err


def _sweep_cmd(spec: Path, out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "toolkit",
        "sweep",
        "run",
        str(spec),
        "--out",
        str(out),
        "--workers",
        "1",
        "--quiet",
        *extra,
    ]


@pytest.mark.slow
def test_sigkill_mid_sweep_then_resume_runs_every_episode_exactly_once(tmp_path):
    spec = write_spec(
        tmp_path,
        "closed_loop:\n  worlds: [indoor-controlled, outdoor-exploratory]\nmodes: [ap, ep]\n"
        f"seeds: 0-1\nconfig: {{{CLOCK}max_cycles: 1}}\n",
    )
    keys = {e.key for e in load_spec(spec).episodes}
    assert len(keys) == 8
    out = tmp_path / "sw"
    proc = subprocess.Popen(_sweep_cmd(spec, out), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 240
    while len(rows.row_files(out)) < 2 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, proc.stderr.read().decode()
    workers = psutil.Process(proc.pid).children(recursive=True)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {p.name: p.read_bytes() for p in rows.row_files(out)}
    assert 2 <= len(before) < 8
    gone, alive = psutil.wait_procs(workers, timeout=20)
    assert not alive, f"pool workers outlived the killed sweep: {alive}"
    res = subprocess.run(_sweep_cmd(spec, out), capture_output=True, text=True, timeout=400)
    assert res.returncode == 0, res.stdout + res.stderr
    assert f"({len(before)} had rows already)" in res.stdout
    after = rows.row_files(out)
    assert {p.stem for p in after} == keys
    for p in after:  # rows finished before the kill were not written again
        if p.name in before:
            assert p.read_bytes() == before[p.name]
    df = pd.read_parquet(out / rows.RESULTS)
    assert sorted(df["key"]) == sorted(keys) and df["error"].isna().all()
    assert not list((out / rows.ROWS).glob(".*"))  # no half-written row left behind
    # and a third run has nothing to do
    res = subprocess.run(_sweep_cmd(spec, out), capture_output=True, text=True, timeout=200)
    assert res.returncode == 0 and "ran 0 episode(s)" in res.stdout


def _pool_workers(pid: int) -> list[psutil.Process]:
    return [
        c
        for c in psutil.Process(pid).children(recursive=True)
        if "spawn_main" in " ".join(c.cmdline()) and "resource_tracker" not in " ".join(c.cmdline())
    ]


@pytest.mark.slow
def test_a_killed_worker_requeues_its_episodes_then_makes_error_rows(tmp_path):
    """The OOM killer's view of a sweep: a pool worker SIGKILLed mid-episode. The first time its episodes go
    back to the queue; episodes in the pool when it breaks twice become WorkerDied rows; --retry-failed
    reruns them."""
    spec = write_spec(
        tmp_path,
        "closed_loop:\n  worlds: [indoor-controlled, outdoor-exploratory]\nmodes: [ap, ep]\n"
        f"config: {{{CLOCK}max_cycles: 1}}\n",
    )
    out = tmp_path / "sw"
    proc = subprocess.Popen(_sweep_cmd(spec, out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 240
    while not rows.row_files(out) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    killed = []
    for _ in range(2):
        while proc.poll() is None and time.monotonic() < deadline:
            ws = [w for w in _pool_workers(proc.pid) if w.pid not in killed]
            if ws:
                break
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()
        ws[0].kill()
        killed.append(ws[0].pid)
        psutil.wait_procs(ws[:1], timeout=20)
    stdout, stderr = proc.communicate(timeout=400)
    assert proc.returncode == 1, stdout + stderr
    df = pd.read_parquet(out / rows.RESULTS)
    died = df[df["error_type"] == "WorkerDied"]
    assert len(df) == 4 and 1 <= len(died) <= 2 and df[df["error_type"] != "WorkerDied"]["error"].isna().all()
    assert "died 2 times" in died["error"].iloc[0]
    res = subprocess.run(_sweep_cmd(spec, out, "--retry-failed"), capture_output=True, text=True, timeout=400)
    assert res.returncode == 0, res.stdout + res.stderr
    df = pd.read_parquet(out / rows.RESULTS)
    assert len(df) == 4 and df["error"].isna().all()


# Fields that depend on where and when an episode ran; with the measured clock also every time the clock
# charged (the wall time of this machine's work), so only the behavior is compared then.
MEASURED_TIME_FIELDS = (
    "behavior_inference_s_per_world",
    "perception_loop_period_s",
    "past_observation_analysis_s",
    "first_task_time_s",
    "second_task_time_s",
    "tasks_json",
    "counts_json",
    "sim_time_s",
)


@pytest.mark.slow
def test_local_pool_and_ray_cluster_give_identical_rows(tmp_path):
    spec = write_spec(
        tmp_path,
        "closed_loop:\n  worlds: [indoor-controlled, outdoor-exploratory]\nmodes: [ap, ep]\n"
        f"config: {{{CLOCK}max_cycles: 2}}\n",
    )
    assert main(["sweep", "run", str(spec), "--out", str(tmp_path / "local"), "--workers", "2", "--quiet"]) == 0
    assert (
        main(["sweep", "run", str(spec), "--out", str(tmp_path / "ray"), "--ray", "auto", "--workers", "2", "--quiet"])
        == 0
    )
    a = pd.read_parquet(tmp_path / "local" / rows.RESULTS)
    b = pd.read_parquet(tmp_path / "ray" / rows.RESULTS)
    assert len(a) == 4 and a["error"].isna().all() and b["error"].isna().all()
    skip = set(rows.PLACE_FIELDS) | set(rows.WALL_FIELDS) | (set() if MODELED else set(MEASURED_TIME_FIELDS))
    cols = [c for c in a.columns if c not in skip]
    pd.testing.assert_frame_equal(a[cols], b[cols])
    assert set(json.loads(a["config_json"][0])) >= {"mode", "seed", "particles"}
    meta = json.loads((tmp_path / "ray" / "sweep.json").read_text())
    assert meta["runs"][-1]["where"].startswith("Ray local instance")


@pytest.mark.slow
def test_replay_episodes_run_the_open_loop_replay_of_a_dataset(tmp_path, capsys):
    from toolkit.ingest.core import IngestOptions, ingest
    from toolkit.sim.record import record_run
    from toolkit.sim.world import load_world

    record_run(load_world("indoor-controlled"), tmp_path / "short.bag", seed=1, max_frames=45, quiet=True)
    ingest([tmp_path / "short.bag"], tmp_path / "ds", IngestOptions(force=True, quiet=True))
    spec = write_spec(
        tmp_path,
        "replay:\n  datasets: [ds, missing-ds]\n  perception_hz: 3\n"
        "  instructions: ['t=0.5:retrieve the ball inside the box']\nmodes: [ap]\n",
    )
    eps = load_spec(spec).episodes
    assert [e.family for e in eps] == ["dataset", "dataset"] and eps[1].content_hash.startswith("missing-")
    out = tmp_path / "sw"
    assert main(["sweep", "run", str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 1
    df = pd.read_parquet(out / rows.RESULTS).set_index("source")
    ok, bad = df.loc[str(tmp_path / "ds")], df.loc[str(tmp_path / "missing-ds")]
    assert pd.isna(ok["error"]), ok["error"]
    assert ok["kind"] == "replay" and ok["cycles"] >= 3 and ok["world"] == "indoor-controlled"
    assert json.loads(ok["detectors_json"]) == [["ball", "box"]]
    assert json.loads(ok["counts_json"])["perception_hz"] == 3.0
    assert bad["error_type"] == "DatasetError"
    from toolkit.sweep.report import build_report

    page = build_report(out)
    assert "<h2>Replays</h2>" in page and str(tmp_path / "ds") in page
