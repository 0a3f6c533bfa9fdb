"""Issue 13, "silently wrong" (items 8-12) and "hangs or blows up" (13, 14, 16, 17): each case is
now an error or a recorded loss, never a normal-looking result."""

from __future__ import annotations

import json
import shutil
import struct
import time
from pathlib import Path

import numpy as np
import pytest
from reliability_helpers import cli, one_line_error

from toolkit.dataset import Dataset
from toolkit.errors import DatasetError, IngestError, IntegrityError, WorldSpecError


@pytest.fixture(scope="module")
def chunked(tmp_path_factory):
    """Recordings whose writers cut small chunks (64 kB), so one damaged chunk leaves others."""
    import mcap.writer as mw
    import rosbags.rosbag1 as rb1

    from toolkit.sim.record import record_run
    from toolkit.sim.world import load_world

    d = tmp_path_factory.mktemp("chunked")
    r1_init, mc_init = rb1.Writer.__init__, mw.Writer.__init__

    def r1(self, path):
        r1_init(self, path)
        self.chunk_threshold = 64 << 10

    def mc(self, output, chunk_size=1 << 20, **kw):
        mc_init(self, output, chunk_size=64 << 10, **kw)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rb1.Writer, "__init__", r1)
        mp.setattr(mw.Writer, "__init__", mc)
        world = load_world("indoor-controlled")
        for fmt, name in (("ros1", "c.bag"), ("mcap", "c.mcap")):
            record_run(world, d / name, fmt=fmt, width=80, height=60, duration_s=3.0, camera_hz=5.0, lidar_hz=10.0,
                       odom_hz=20.0, quiet=True)
    return {"ros1": d / "c.bag", "mcap": d / "c.mcap"}


def _opts(**kw):
    from toolkit.ingest.core import IngestOptions

    return IngestOptions(quiet=True, workers=1, **kw)


# 8 ---------------------------------------------------------------------------------------------
def test_missing_rgb_stream_is_an_error_not_black_images(capsys, ds_copy):
    (ds_copy / "data" / "rgb.parquet").unlink()
    with pytest.raises(DatasetError, match="rgb.parquet is missing"):
        next(Dataset.open(ds_copy).frames())
    rc, out, _err = cli(capsys, "dataset", "validate", ds_copy)
    assert rc == 1 and "rgb.parquet: missing" in out


def test_missing_depth_stream_is_an_error(ds_copy):
    (ds_copy / "data" / "depth.parquet").unlink()
    with pytest.raises(DatasetError, match="depth.parquet is missing"):
        next(Dataset.open(ds_copy).frames())


# 9 ---------------------------------------------------------------------------------------------
def _flip(p: Path, at: float = 0.5, n: int = 16) -> None:
    b = bytearray(p.read_bytes())
    i = int(len(b) * at)
    b[i : i + n] = bytes(x ^ 0xFF for x in b[i : i + n])
    p.write_bytes(bytes(b))


def test_flipped_bytes_in_an_onnx_detector_are_refused(tmp_path):
    from toolkit.perception.detector import make_session

    src = Path(__file__).resolve().parents[2] / "models" / "detectors"
    for f in ("ball.onnx", "ball.json"):
        shutil.copy(src / f, tmp_path / f)
    make_session(tmp_path / "ball.onnx")  # intact: loads
    _flip(tmp_path / "ball.onnx", 0.8)
    with pytest.raises(IntegrityError, match="sha256"):
        make_session(tmp_path / "ball.onnx")


def test_nan_weights_in_an_onnx_model_are_refused(tmp_path):
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    from toolkit.integrity import verified_onnx

    w = numpy_helper.from_array(np.array([[np.nan, 1.0]], np.float32), "w")
    g = helper.make_graph([helper.make_node("MatMul", ["x", "w"], ["y"])], "g",
                          [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 1])],
                          [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, 2])], [w])
    onnx.save(helper.make_model(g), tmp_path / "own.onnx")
    with pytest.raises(IntegrityError, match="NaN"):
        verified_onnx(tmp_path / "own.onnx")


def _nlu_copy(tmp_path: Path) -> Path:
    """The shipped NLU models saved again through save_model (so their metadata has checksums)."""
    from toolkit.nlu.models import DEFAULT_DIR, MODEL_NAMES, load_model, save_model

    out = tmp_path / "nlu"
    for name in MODEL_NAMES:
        model, meta = load_model(name, DEFAULT_DIR)
        keep = {k: v for k, v in meta.items() if k not in ("format", "model", "space", "phrase_features", "symbol_features", "sha256")}
        save_model(model, name, out, keep)
    return out


def test_flipped_bytes_in_a_safetensors_model_are_refused(tmp_path):
    from toolkit.nlu.models import load_model

    d = _nlu_copy(tmp_path)
    assert json.loads((d / "behavior.json").read_text())["sha256"]
    load_model("behavior", d)
    _flip(d / "behavior.safetensors", 0.7, 4)
    with pytest.raises(IntegrityError, match="behavior.safetensors.*sha256"):
        load_model("behavior", d)


def test_nan_weights_in_a_safetensors_model_are_refused(tmp_path):
    from safetensors.numpy import load, save

    from toolkit.nlu.models import load_model

    d = _nlu_copy(tmp_path)
    W = load((d / "behavior.safetensors").read_bytes())["W"]
    W[0, 0] = np.nan
    (d / "behavior.safetensors").write_bytes(save({"W": W}))
    meta = json.loads((d / "behavior.json").read_text())
    del meta["sha256"]  # even a model without a checksum (written before checksums) is checked for NaN
    (d / "behavior.json").write_text(json.dumps(meta))
    with pytest.raises(IntegrityError, match="NaN"):
        load_model("behavior", d)


# 10 --------------------------------------------------------------------------------------------
def _damage_one_png(ds: Path) -> int:
    """Zero the middle of one stored PNG in rgb.parquet; returns its row."""
    import pyarrow.parquet as pq

    p = ds / "data" / "rgb.parquet"
    t = pq.read_table(p, columns=["data"])
    row = t.num_rows // 2
    png = t.column("data")[row].as_py()
    b = bytearray(p.read_bytes())
    at = bytes(b).find(png)
    assert at > 0, "the PNG bytes are stored as they are (no page compression)"
    mid = at + len(png) // 2
    b[mid : mid + 64] = b"\0" * 64
    p.write_bytes(bytes(b))
    return row


def test_validate_full_names_the_frame_and_file_of_a_bad_image(capsys, ds_copy):
    row = _damage_one_png(ds_copy)
    rc, out, _err = cli(capsys, "dataset", "validate", ds_copy, "--full")
    assert rc == 1
    assert f"rgb.parquet row {row}" in out and "cannot be decoded" in out
    frame = next(i for i, fr in enumerate(Dataset.open(ds_copy).frame_rows()) if fr["rgb_row"] == row)
    with pytest.raises(DatasetError, match=rf"frame {frame}: .*rgb.parquet row {row}"):
        for fr in Dataset.open(ds_copy).frames():
            _ = fr.rgb


# 11 --------------------------------------------------------------------------------------------
def test_a_bag_without_camera_is_refused_and_an_empty_dataset_is_invalid(capsys, logs, tmp_path):
    rc, _out, err = cli(capsys, "ingest", logs["ros1"], "--out", tmp_path / "d", "--topic", "rgb=", "--quiet")
    one_line_error(rc, err, "no frames", "no camera topic")
    assert not (tmp_path / "d").exists()
    rc, _out, _err = cli(capsys, "ingest", logs["ros1"], "--out", tmp_path / "d", "--topic", "rgb=", "--quiet", "--allow-empty")
    assert rc == 0
    rc, out, _err = cli(capsys, "dataset", "validate", tmp_path / "d")
    assert rc == 1 and "no frames" in out


@pytest.mark.parametrize("flag, value", [("--max-depth-skew-ms", "-5"), ("--max-pose-skew-ms", "nan"),
                                         ("--max-scan-skew-ms", "inf"), ("--workers", "-1")])
def test_bad_sync_and_worker_options_are_refused(capsys, logs, tmp_path, flag, value):
    rc, _out, err = cli(capsys, "ingest", logs["ros1"], "--out", tmp_path / "d", flag, value, "--quiet")
    one_line_error(rc, err, flag)


# 12 --------------------------------------------------------------------------------------------
def test_mcap_salvage_records_a_damaged_chunk(chunked, tmp_path):
    from toolkit.ingest.mcapfile import OP_CHUNK, McapFile

    p = tmp_path / "d.mcap"
    shutil.copy(chunked["mcap"], p)
    with open(p, "rb") as f:
        chunks = [(o, len(c)) for o, op, c in McapFile(p)._records(f, 8) if op == OP_CHUNK]
    assert len(chunks) > 4
    o, n = chunks[len(chunks) // 2]
    b = bytearray(p.read_bytes())
    b[o + n // 2 : o + n // 2 + 8] = b"\xff" * 8  # message data: only the chunk CRC can tell
    p.write_bytes(bytes(b))
    with pytest.raises(IngestError, match="CRC"):
        from toolkit.ingest.core import ingest

        ingest([p], tmp_path / "a", _opts())
    s = ingest([p], tmp_path / "b", _opts(salvage=True))
    dmg = Dataset.open(tmp_path / "b").info["salvage"]["damage"]
    assert len(dmg) == 1 and dmg[0]["offset"] == o and "CRC" in dmg[0]["what"] and s.lost_bytes > 0


@pytest.mark.parametrize("how", ["length", "field"])
def test_ros1_salvage_skips_a_corrupt_chunk_header(chunked, tmp_path, how):
    from toolkit.ingest.core import ingest
    from toolkit.ingest.ros1 import OP_CHUNK, Ros1Bag

    p = tmp_path / "d.bag"
    shutil.copy(chunked["ros1"], p)
    whole = ingest([p], tmp_path / "whole", _opts())
    bag = Ros1Bag(p)
    with open(p, "rb") as f:
        chunks = [o for o, op, _h, _d in bag._records(f, bag.records_start, bag.index_pos) if op == OP_CHUNK]
    assert len(chunks) > 4
    o = chunks[1]
    b = bytearray(p.read_bytes())
    if how == "length":
        b[o : o + 4] = struct.pack("<I", 0xFFFFFFF0)  # looks like a truncation
    else:
        b[o + 10 : o + 16] = b"\xff" * 6  # garbage inside the header fields
    p.write_bytes(bytes(b))
    s = ingest([p], tmp_path / "s", _opts(salvage=True))
    dmg = Dataset.open(tmp_path / "s").info["salvage"]["damage"]
    assert len(dmg) == 1 and dmg[0]["offset"] == o and f"next intact chunk at byte {chunks[2]}" in dmg[0]["what"]
    assert "truncated" not in dmg[0]["what"]
    assert s.frames >= whole.frames - 3  # one small chunk of frames lost, the rest kept
    assert s.messages > 0.8 * whole.messages


# 13, 14, 16 -------------------------------------------------------------------------------------
def test_yaml_alias_bomb_is_refused_quickly(capsys, tmp_path):
    lines = ["format: aptk-world/1", "name: bomb", "environment: indoor", 'a: &a ["x","x","x","x","x","x","x","x","x"]']
    for i, c in enumerate("bcdefghij"):
        prev = "abcdefghij"[i]
        lines.append(f"{c}: &{c} [" + ",".join([f"*{prev}"] * 9) + "]")
    (tmp_path / "bomb.yaml").write_text("\n".join(lines) + "\n")
    t0 = time.perf_counter()
    rc, _out, err = cli(capsys, "sim", "validate", tmp_path / "bomb.yaml")
    assert time.perf_counter() - t0 < 20
    one_line_error(rc, err, "aliases expand")


def _grid_world(n: int) -> dict:
    side = int(n ** 0.5) + 1
    objs = [{"id": f"o{i}", "class": "ball", "pose": {"x": 2 + 1.5 * (i % side), "y": 2 + 1.5 * (i // side)}} for i in range(n)]
    return {"format": "aptk-world/1", "name": "big", "environment": "outdoor",
            "bounds": {"min": [0, 0], "max": [4 + 1.5 * side, 4 + 1.5 * side]}, "robot_start": {"x": 0.6, "y": 0.6},
            "objects": objs}


def test_many_objects_validate_in_linear_time():
    import yaml

    from toolkit.sim.world import parse_world_text

    n = 5_000  # 2,000 took 86 s before the spatial index (quadratic: 5,000 would take about 9 minutes)
    text = yaml.safe_dump(_grid_world(n))
    t0 = time.process_time()
    world = parse_world_text(text, "big.yaml")
    world.relations()
    assert time.process_time() - t0 < 15  # CPU seconds; about 1 s here
    assert len(world.objects) == n


def test_the_spatial_index_still_finds_overlaps():
    import yaml

    from toolkit.sim.world import parse_world_text

    w = _grid_world(400)
    w["objects"][-1]["pose"] = dict(w["objects"][-2]["pose"])
    with pytest.raises(WorldSpecError, match="'o399' overlaps 'o398'"):
        parse_world_text(yaml.safe_dump(w), "big.yaml")
    w = _grid_world(400)
    w["obstacles"] = [{"id": "wall", "type": "wall", "from": [0.5, 2.0], "to": [40.0, 2.0]}]  # through the first row
    with pytest.raises(WorldSpecError, match="overlaps obstacle 'wall'"):
        parse_world_text(yaml.safe_dump(w), "big.yaml")


def test_huge_world_bounds_are_refused_before_allocating(capsys, tmp_path):
    from toolkit.sim.world import BUNDLED_DIR

    text = (BUNDLED_DIR / "indoor-controlled.yaml").read_text().replace("max: [8.0, 8.0]", "max: [1000000.0, 1000000.0]")
    (tmp_path / "huge.yaml").write_text(text)
    rc, _out, err = cli(capsys, "run", "--world-file", tmp_path / "huge.yaml", "--mode", "ap", "--quiet")
    one_line_error(rc, err, "bounds", "at most 200 m")


def test_huge_replay_bounds_are_refused(capsys, dataset):
    rc, _out, err = cli(capsys, "replay", dataset, "--bounds", "0,0,1e6,1e6", "--quiet")
    one_line_error(rc, err, "--bounds", "at most 200 m")


# 17 --------------------------------------------------------------------------------------------
def test_ingest_output_inside_the_input_bag_folder_is_refused(capsys, logs):
    rc, _out, err = cli(capsys, "ingest", logs["ros2-mcap"], "--out", logs["ros2-mcap"] / "inner", "--quiet")
    one_line_error(rc, err, "inside the input")
    assert not (logs["ros2-mcap"] / "inner").exists()
