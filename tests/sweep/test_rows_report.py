"""Rows on disk (one atomic Parquet file per episode, read by pandas, polars and DuckDB) and the report
built from them. The rows here come from result entries shaped as run_closed_loop writes them."""

from __future__ import annotations

import json
import re

import pytest

from toolkit.replay.metrics import TABLE1_KEYS
from toolkit.sweep import rows
from toolkit.sweep.report import build_report, paired
from toolkit.sweep.runner import prepare
from toolkit.sweep.spec import parse_spec_text

SPEC = """\
name: synthetic
closed_loop:
  worlds: [indoor-controlled, outdoor-exploratory]
modes: [ap, ep]
seeds: 0-2
"""


def entry(mode: str, first: float | None, second: float | None) -> dict:
    t1 = {k: 0.0 for k in TABLE1_KEYS}
    t1.update(
        first_task_time_s=first,
        second_task_time_s=second,
        first_task_success=first is not None,
        second_task_success=second is not None,
        total_detected_objects=7,
    )
    tasks = [
        {
            "text": "retrieve the ball inside the box",
            "behavior": "retrieve",
            "chosen_target": "obj1",
            "success": first is not None,
            "time_s": first,
            "cycles": 12,
        }
    ]
    return {
        "mode": mode,
        "source": {"kind": "closed_loop", "world": "w", "dataset": None},
        "config": {"mode": mode, "compute": "husky-2019"},
        "table1": t1,
        "tasks": tasks,
        "stages": {},
        "counts": {"cycles": 12, "sim_time_s": 100.0},
        "detectors": [["ball"]],
    }


@pytest.fixture()
def sweep(tmp_path):
    s = parse_spec_text(SPEC, str(tmp_path / "spec.yaml"), base=tmp_path)
    out = tmp_path / "sw"
    prepare(s, out)
    for i, ep in enumerate(s.episodes):
        if ep.source == "outdoor-exploratory" and ep.seed == 2 and ep.mode == "ep":
            row = rows.error_row(ep, ValueError("boom"))
        else:
            ap = ep.mode == "ap"
            row = rows.row_from_entry(
                ep, entry(ep.mode, (100.0 if ap else 200.0) + ep.seed, None if ep.seed == 1 else 50.0), world_hash="h"
            )
        row.update(wall_s=10.0 + i, host="h1", pid=1, started_utc="t")
        rows.write_log(out, ep.key, "log\n")
        rows.write_row(out, row)
    return s, out


def test_rows_are_one_file_per_episode_and_read_by_pandas_polars_duckdb(sweep):
    s, out = sweep
    files = list((out / rows.ROWS).iterdir())
    assert len(files) == len(s.episodes) and not [f for f in files if f.name.startswith(".")]
    import duckdb
    import pandas as pd
    import polars as pl

    path = rows.compact(out)
    df = pd.read_parquet(path)
    assert len(df) == 12 and set(df["key"]) == {e.key for e in s.episodes}
    assert pd.read_parquet(out / rows.ROWS).shape == df.shape  # the rows folder is a table too
    assert pl.read_parquet(path).height == 12
    assert pl.scan_parquet(str(out / rows.ROWS / "*.parquet")).select(pl.len()).collect().item() == 12
    n_err = duckdb.sql(f"select count(*) from read_parquet('{path}') where error is not null").fetchall()[0][0]
    assert n_err == 1
    assert rows.failed_keys(out) == set(df.loc[df["error"].notna(), "key"])
    ok = df[df["error"].isna()]
    assert (ok["clock"] == "husky-2019").all() and (ok["cycles"] == 12).all()
    assert json.loads(ok["behaviors_json"].iloc[0])[0][:2] == ["retrieve", "obj1"]


def test_a_narrower_spec_keeps_the_other_rows_on_disk_but_out_of_its_results(sweep, tmp_path):
    s, out = sweep
    narrow = parse_spec_text(SPEC.replace("seeds: 0-2", "seeds: 0-1"), str(tmp_path / "spec.yaml"), base=tmp_path)
    kept = {e.key for e in narrow.episodes}
    assert kept < {e.key for e in s.episodes}  # the same episodes' keys, fewer of them
    import pandas as pd

    df = pd.read_parquet(rows.compact(out, kept))
    assert set(df["key"]) == kept and len(df) == 8
    assert rows.done_keys(out) == {e.key for e in s.episodes}  # nothing deleted


def test_paired_ratios_join_ap_and_ep_of_one_world_and_seed(sweep):
    _, out = sweep
    df = rows.read_rows(out).to_pandas()
    j = paired(df[df["error"].isna()])
    assert len(j) == 5  # 6 pairs, one EP row failed
    r = j.set_index(["source", "seed"])["first_ratio"]
    assert r[("indoor-controlled", 1)] == pytest.approx(101 / 201)


def test_report_is_one_self_contained_page(sweep):
    s, out = sweep
    html = build_report(out)
    assert "<h1>Sweep synthetic</h1>" in html
    assert len(re.findall(r'src="data:image/png;base64,', html)) >= 3  # success, ratios, task times
    assert "http" not in re.sub(r'data:image/png;base64,[^"]+', "", html)  # nothing fetched from elsewhere
    # Wilson intervals: indoor AP both tasks 2/3 (seed 1 has no second task)
    assert "4/6 = 0.67 [0.30, 0.90]" in html  # both worlds' AP rows of family 'bundled': seeds 0 and 2 done
    bad = next(e for e in s.episodes if e.source == "outdoor-exploratory" and e.seed == 2 and e.mode == "ep")
    assert f"aptk sweep episode {out} {bad.key}" in html and "ValueError: boom" in html
    assert str(out / "logs" / f"{bad.key}.log") in html
    assert f"--rerun {bad.key}.rrd" in html
    assert "seeds: 0-2" in html  # the spec itself


def test_a_folder_that_is_not_a_sweep_is_never_written_into(tmp_path):
    from toolkit.sweep.runner import SweepError

    s = parse_spec_text(SPEC, str(tmp_path / "spec.yaml"), base=tmp_path)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    with pytest.raises(SweepError, match="not a sweep folder and not empty"):
        prepare(s, mine)
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]
    (tmp_path / "afile").write_text("x")
    with pytest.raises(SweepError, match="not a folder"):
        prepare(s, tmp_path / "afile")
