"""Table 1 metrics, the results JSON + Parquet writer, and `aptk compare`."""

import json

import pandas as pd
import pytest

from toolkit.cli import main
from toolkit.config import RunConfig
from toolkit.messages import StepResult
from toolkit.replay.compare import compare
from toolkit.replay.metrics import TABLE1_KEYS, RunMetrics, TaskRecord
from toolkit.replay.results import ResultsError, read_results, write_results


def step(behavior_s, worlds, cycle_s, detected):
    return StepResult(0, "ap", (), (), (), None, 1.0, {"behavior": behavior_s, "cycle": cycle_s}, worlds=worlds, detected_objects=detected)


def entry(mode, first, cycle):
    m = RunMetrics(mode)
    m.on_step(step(0.02, 10, cycle, 3))
    m.on_step(step(0.04, 10, cycle * 3, 5))
    m.reanalysis_s = 1.5 if mode == "ap" else 0.0
    m.tasks = [TaskRecord("retrieve the ball inside the box", time_s=first, success=True),
               TaskRecord("pick up the crackers box inside the box", time_s=None, success=False)]
    return {"mode": mode, "source": {"kind": "closed_loop", "world": "w"}, "config": RunConfig(mode=mode).to_dict(),
            "table1": m.table1(), "tasks": [t.to_dict() for t in m.tasks], "stages": {}}


def test_table1_figures():
    t = entry("ap", 100.0, 0.1)["table1"]
    assert set(t) == set(TABLE1_KEYS)
    assert t["behavior_inference_s_per_world"] == pytest.approx(0.06 / 20)
    assert t["perception_loop_period_s"] == pytest.approx(0.2)
    assert t["past_observation_analysis_s"] == 1.5
    assert t["first_task_time_s"] == 100.0 and t["second_task_time_s"] is None
    assert t["total_detected_objects"] == 5
    assert t["first_task_success"] is True and t["second_task_success"] is False


def test_results_json_and_parquet_round_trip(tmp_path):
    j, pq = write_results(tmp_path / "r.json", [entry("ap", 100.0, 0.1), entry("ep", 200.0, 0.5)], command="aptk run --mode both")
    doc = read_results(j)
    assert doc["command"] == "aptk run --mode both"
    assert [r["mode"] for r in doc["runs"]] == ["ap", "ep"]
    assert doc["runs"][0]["config"]["particles"] == 10
    df = pd.read_parquet(pq)
    assert list(df["mode"]) == ["ap", "ep"]
    assert df["first_task_time_s"].tolist() == [100.0, 200.0]
    assert json.loads(df["config_json"][1])["mode"] == "ep"
    assert pd.isna(df["second_task_time_s"][0])


def test_compare_prints_ratios(tmp_path, capsys):
    a, _ = write_results(tmp_path / "a.json", [entry("ap", 100.0, 0.1), entry("ep", 200.0, 0.5)], command="x")
    b, _ = write_results(tmp_path / "b.json", [entry("ap", 50.0, 0.1)], command="y")
    text = compare([a])
    row = next(l for l in text.splitlines() if l.startswith("first task time"))
    assert row.split()[-3:] == ["100.0", "200.0", "0.50"]  # AP, EP, AP/EP
    assert main(["compare", str(a), str(b)]) == 0
    out = capsys.readouterr().out
    row = next(l for l in out.splitlines() if l.startswith("first task time"))
    assert row.split()[-1] == "0.50"  # b:ap / a:ap
    assert "b:ap/a:ap" in out


def test_compare_errors_are_clear(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{\"x\": 1}")
    assert main(["compare", str(bad)]) == 2
    assert "not an aptk results file" in capsys.readouterr().err
    assert main(["compare", str(tmp_path / "missing.json")]) == 2
    assert "not found" in capsys.readouterr().err
    with pytest.raises(ResultsError):
        read_results(bad)
