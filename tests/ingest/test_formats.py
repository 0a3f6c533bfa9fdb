"""Every input format ingests into the same dataset; poses, images and streams come out right."""

from __future__ import annotations

import numpy as np
import pyarrow.parquet as pq
import pytest

import synth
from toolkit.dataset import Dataset
from toolkit.ingest.core import ingest

FORMATS = ["ros1", "ros1_lz4", "ros1_bz2", "ros2_sqlite3", "ros2_mcap", "mcap_ros1", "mcap_ros2"]


@pytest.fixture(scope="module")
def datasets(logs, tmp_path_factory):
    d = tmp_path_factory.mktemp("ds")
    return {k: (ingest([logs[k]], d / k, synth.opts()), d / k) for k in FORMATS}


@pytest.mark.parametrize("fmt", FORMATS)
def test_every_format_gives_synchronized_frames(datasets, fmt):
    summary, path = datasets[fmt]
    ds = Dataset.open(path)
    n = len(synth.camera_stamps(2.0))
    assert len(ds) == summary.frames == n
    stamps = synth.camera_stamps(2.0)
    for fr in ds.frames():
        assert fr.stamp_ns == stamps[fr.index]
        want = synth.expected_camera(fr.stamp_ns)
        # 7 ms between TF samples: only right if interpolated along map -> odom -> base_link -> ... -> optical
        assert np.allclose(fr.camera_pose.translation, want.translation, atol=1e-9)
        assert abs(abs(np.dot(fr.camera_pose.rotation, want.rotation)) - 1) < 1e-9
        assert np.array_equal(fr.rgb, synth.color_pixels(fr.index))  # PNG is lossless, channel order kept
        assert fr.depth.dtype == np.float32 and fr.depth[0, 0] == 0.0
        assert fr.depth[1, 1] == pytest.approx((1000 + 10 * fr.index) / 1000.0)
        assert fr.scan is not None and len(fr.scan.ranges) == 90
        assert fr.scan.sensor_pose.translation == pytest.approx(synth.BASE_LASER.translation)
        assert fr.ground_truth["stamp_ns"] == fr.stamp_ns
        assert fr.odom_pose.translation[0] == pytest.approx(synth.odom_base(fr.stamp_ns).translation[0])
    assert ds.intrinsics.fx == 30.0 and ds.intrinsics.width == synth.W
    assert ds.instructions() == [(synth.T0 + 500_000_000, "retrieve the ball inside the box")]


def test_formats_agree_row_by_row(datasets):
    ref = pq.read_table(datasets["ros1"][1] / "frames.parquet")
    for fmt in FORMATS[1:]:
        t = pq.read_table(datasets[fmt][1] / "frames.parquet")
        assert t.column("stamp_ns").equals(ref.column("stamp_ns")), fmt
        a = np.asarray(t.column("camera_pose").to_pylist())
        b = np.asarray(ref.column("camera_pose").to_pylist())
        assert np.allclose(a, b, atol=1e-12), fmt


def test_world_and_info(datasets):
    ds = Dataset.open(datasets["ros1"][1])
    w = ds.world()
    assert w is not None and w.name == "indoor-controlled" and len(w.objects) > 0
    info = ds.info
    assert info["format"] == "aptk-dataset" and info["format_version"].startswith("1.")
    src = info["sources"][0]
    assert len(src["sha256"]) == 64 and src["size"] > 0
    assert info["profile"]["roles"]["rgb"] == {"topic": "/camera/color/image_raw", "type": "sensor_msgs/msg/Image", "how": "profile"}
    assert info["topics"]["/odometry/filtered"]["count"] == 101
    assert info["sync"]["frames"] == len(ds) and info["sync"]["dropped"] == {}
    assert info["sync"]["skew"]["tf"]["max_ns"] == synth.CAM_OFFSET_NS
    assert info["camera"]["intrinsics"]["cx"] == 15.5
    assert info["streams"]["rgb"]["rate_hz"] == pytest.approx(10.0)
    assert info["clocks"]["notes"] == []  # tf carries several transforms per stamp: not duplicates
    assert Dataset.open(datasets["ros1_lz4"][1]).world() is None


def test_readable_without_project_code(datasets):
    import duckdb
    import pandas as pd
    import polars as pl

    path = datasets["ros2_mcap"][1]
    df = pd.read_parquet(path / "frames.parquet")
    assert len(df) == 20 and len(df["camera_pose"].iloc[0]) == 7
    assert pl.read_parquet(path / "data" / "odometry.parquet").height == 101
    n = duckdb.sql(f"SELECT count(*) FROM read_parquet('{path / 'data' / 'rgb.parquet'}') WHERE format = 'png'").fetchall()[0][0]
    assert n == 20
    meta = pq.ParquetFile(path / "data" / "rgb.parquet").metadata
    assert meta.row_group(0).column(0).compression == "ZSTD"


def test_split_bags_merge_in_time_order(logs, tmp_path):
    parts = synth.write_ros1(tmp_path / "split.bag", split=3)
    s = ingest(parts, tmp_path / "ds", synth.opts())
    whole = Dataset.open(tmp_path / "ds")
    assert s.frames == 20 and len(whole.info["sources"]) == 3
    one = ingest([logs["ros1_lz4"]], tmp_path / "one", synth.opts())
    a = pq.read_table(tmp_path / "ds" / "frames.parquet").drop(["log_time_ns"])
    b = pq.read_table(tmp_path / "one" / "frames.parquet").drop(["log_time_ns"])
    assert a.equals(b) and one.frames == 20


@pytest.mark.parametrize("codec", ["jpeg", "raw"])
def test_image_codecs(logs, tmp_path, codec):
    ingest([logs["ros1"]], tmp_path / codec, synth.opts(image_codec=codec))
    ds = Dataset.open(tmp_path / codec)
    fr = next(ds.frames(5, 6))
    rgb = pq.read_table(tmp_path / codec / "data" / "rgb.parquet", columns=["format"]).column("format").to_pylist()
    assert set(rgb) == {codec}
    comp = pq.ParquetFile(tmp_path / codec / "data" / "rgb.parquet").metadata.row_group(0).column(9)
    assert comp.path_in_schema == "data"
    assert comp.compression == ("ZSTD" if codec == "raw" else "UNCOMPRESSED")  # zstd cannot shrink JPEG
    if codec == "raw":
        assert np.array_equal(fr.rgb, synth.color_pixels(5))
        assert fr.depth[1, 1] == pytest.approx(1.05)
    else:
        assert np.abs(fr.rgb.astype(int) - synth.color_pixels(5)).mean() < 4
        assert fr.depth[1, 1] == pytest.approx(1.05)  # depth stays lossless PNG


def test_compressed_images_pass_through(tmp_path):
    import cv2

    p = synth.write_mcap(tmp_path / "c.mcap", ros=2, compressed=True)
    ingest([p], tmp_path / "ds", synth.opts())
    t = pq.read_table(tmp_path / "ds" / "data" / "rgb.parquet")
    data = t.column("data")[3].as_py()
    ok, enc = cv2.imencode(".jpg", synth.color_pixels(3)[..., ::-1])
    assert data == enc.tobytes()  # the bytes as recorded, no re-encoding
    assert t.column("format")[3].as_py() == "jpeg" and t.column("width")[3].as_py() == synth.W
    fr = next(Dataset.open(tmp_path / "ds").frames())
    assert fr.rgb.shape == (synth.H, synth.W, 3)


def test_mcap_export_opens_with_ros2_schemas(logs, tmp_path):
    from rosbags.highlevel import AnyReader

    ingest([logs["ros1"]], tmp_path / "ds", synth.opts(mcap=True))
    p = tmp_path / "ds" / "dataset.mcap"
    with AnyReader([p]) as r:
        topics = {c.topic: c.msgtype for c in r.connections}
        assert topics["/camera/color/image_raw/compressed"] == "sensor_msgs/msg/CompressedImage"
        assert topics["/tf"] == "tf2_msgs/msg/TFMessage"
        counts = {}
        for c, t, raw in r.messages():
            msg = r.deserialize(raw, c.msgtype)
            counts[c.topic] = counts.get(c.topic, 0) + 1
            if c.topic == "/camera/aligned_depth_to_color/image_raw" and counts[c.topic] == 1:
                assert msg.encoding == "16UC1" and msg.width == synth.W
            if c.topic == "/tf" and counts[c.topic] == 1:
                tr = msg.transforms[0]
                assert tr.header.frame_id == "map" and tr.child_frame_id == "camera_color_optical_frame"
                want = synth.expected_camera(synth.camera_stamps(2.0)[0])
                assert tr.transform.translation.x == pytest.approx(want.translation[0])
    assert counts["/camera/color/image_raw/compressed"] == 20 and counts["/instruction"] == 1
    assert Dataset.open(tmp_path / "ds").info["mcap"]["topics"]["/scan"] == 20


def test_mcap_export_decodes_in_rerun(logs, tmp_path):
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    rerun = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
    if rerun is None:
        pytest.skip("the rerun command line (rerun-sdk) is not installed")
    ingest([logs["mcap_ros2"]], tmp_path / "ds", synth.opts(mcap=True))
    rrd = tmp_path / "x.rrd"
    # no raw fallback: every channel must be understood by Rerun's ROS 2 message decoders
    subprocess.run([rerun, "mcap", "convert", "--disable-raw-fallback", str(tmp_path / "ds" / "dataset.mcap"),
                    "-o", str(rrd)], check=True, capture_output=True, timeout=120)
    stats = subprocess.run([rerun, "rrd", "stats", str(rrd)], check=True, capture_output=True, text=True, timeout=120)
    for topic in ("/camera/color/image_raw/compressed", "/camera/aligned_depth_to_color/image_raw", "/tf", "/scan"):
        assert f"{topic}:" in stats.stdout
