"""A short simulator recording in each of its formats ingests; and the command line end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

import synth
from toolkit.cli import main
from toolkit.dataset import Dataset
from toolkit.ingest.core import ingest

record = pytest.importorskip("toolkit.sim.record", reason="the simulator recorder (toolkit.sim.record) is not built yet")
SIM_FORMATS = {"ros1": "run.bag", "ros2-mcap": "run_r2", "mcap": "run.mcap"}


@pytest.fixture(scope="module")
def sim_runs(tmp_path_factory):
    from toolkit.sim.world import load_world

    d = tmp_path_factory.mktemp("sim")
    world = load_world("indoor-controlled")
    out = {}
    for fmt, name in SIM_FORMATS.items():
        record.record_run(world, d / name, fmt=fmt, duration_s=1.5, quiet=True, seed=3,
                          instructions=[(0.5, "retrieve the ball inside the box")])
        ingest([d / name], d / f"ds_{name}", synth.opts(mcap=(fmt == "ros1")))
        out[fmt] = d / f"ds_{name}"
    return out


@pytest.mark.parametrize("fmt", list(SIM_FORMATS))
def test_sim_recording_ingests_with_true_camera_poses(sim_runs, fmt):
    ds = Dataset.open(sim_runs[fmt])
    assert len(ds) >= 20 and ds.info["sync"]["dropped"] == {}
    assert ds.world() is not None and ds.world().name == "indoor-controlled"
    assert [t for _s, t in ds.instructions()] == ["retrieve the ball inside the box"]
    assert ds.intrinsics.width == 320 and ds.intrinsics.height == 240
    for fr in ds.frames(0, 5):
        gt = fr.ground_truth
        assert gt is not None and gt["stamp_ns"] == fr.stamp_ns
        # map -> odom is the localizer's correction, so the TF chain gives the true camera pose
        assert np.allclose(fr.camera_pose.as_pose7()[:3], gt["camera_pose"][:3], atol=1e-6)
        assert fr.rgb.shape == (240, 320, 3) and fr.depth.shape == (240, 320)
        assert fr.depth.max() > 0.1 and fr.scan is not None


def test_sim_formats_agree(sim_runs):
    a = Dataset.open(sim_runs["ros1"])
    b = Dataset.open(sim_runs["mcap"])
    fa, fb = next(a.frames(3, 4)), next(b.frames(3, 4))
    assert fa.stamp_ns == fb.stamp_ns and np.array_equal(fa.rgb, fb.rgb) and np.array_equal(fa.depth, fb.depth)
    assert (sim_runs["ros1"] / "dataset.mcap").is_file()


def test_cli_ingest_info_validate(logs, tmp_path, capsys):
    out = tmp_path / "ds"
    rc = main(["ingest", str(logs["ros1"]), "--out", str(out), "--quiet", "--topic", "scan=", "--image-codec", "jpeg"])
    assert rc == 0
    text = capsys.readouterr().out
    assert f"wrote {out}: 20 frames" in text
    assert main(["dataset", "info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "frames    20 of 20 RGB messages" in text and "/camera/color/image_raw" in text and "codec jpeg" in text
    assert "scan " not in text.split("streams")[1].split("frames")[0]  # the scan role was left out
    assert main(["dataset", "validate", str(out)]) == 0
    assert "valid" in capsys.readouterr().out
    assert main(["dataset", "info", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["image_codec"] == "jpeg"
    # errors: one line, exit 2, no traceback
    assert main(["ingest", str(logs["ros1"]), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("aptk: error:") and "--force" in err and "Traceback" not in err


def test_validate_finds_problems(logs, tmp_path, capsys):
    out = tmp_path / "ds"
    ingest([logs["ros1"]], out, synth.opts())
    info = json.loads((out / "meta" / "info.json").read_text())
    info["streams"]["rgb"]["rows"] = 99
    (out / "meta" / "info.json").write_text(json.dumps(info))
    (out / "data" / "depth.parquet").write_bytes(b"not parquet")
    assert main(["dataset", "validate", str(out)]) == 1
    text = capsys.readouterr().out
    assert "rgb.parquet: 20 rows but info.json says 99" in text and "depth.parquet: not a readable Parquet file" in text
    assert main(["dataset", "info", str(tmp_path / "nope")]) == 2
    assert "no such dataset" in capsys.readouterr().err
