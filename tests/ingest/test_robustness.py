"""Damaged, empty, unindexed and odd logs: clear errors, salvage, atomic output."""

from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import synth
from toolkit.dataset import Dataset
from toolkit.errors import IngestError
from toolkit.ingest.core import ingest

REPO = Path(__file__).resolve().parents[2]


def _siblings(out: Path) -> list[str]:
    return sorted(p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}") or p.name == out.name)


def _chunk_offsets(path: Path) -> list[int]:
    from toolkit.ingest.ros1 import OP_CHUNK, Ros1Bag

    bag = Ros1Bag(path)
    with open(path, "rb") as f:
        return [off for off, op, _h, _d in bag._records(f, bag.records_start, bag.index_pos) if op == OP_CHUNK]


def test_truncated_ros1_names_offset_and_salvage_keeps_the_rest(logs, tmp_path):
    data = logs["ros1"].read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    out = tmp_path / "ds"
    with pytest.raises(IngestError) as e:
        ingest([cut], out, synth.opts())
    msg = str(e.value)
    assert str(cut) in msg and "byte" in msg and "--salvage" in msg
    assert not out.exists() and _siblings(out) == []
    s = ingest([cut], out, synth.opts(salvage=True))
    assert 0 < s.frames < 20 and s.lost_bytes > 0
    dmg = Dataset.open(out).info["salvage"]["damage"]
    assert dmg and dmg[0]["file"] == str(cut) and dmg[0]["offset"] > 0
    assert any("salvaged" in line for line in s.lines())


def test_corrupt_lz4_chunk_is_named_and_skipped_when_salvaging(logs, tmp_path):
    src = logs["ros1_lz4"]
    offs = _chunk_offsets(src)
    assert len(offs) > 3
    data = bytearray(src.read_bytes())
    bad_at = offs[2]
    data[bad_at + 200 : bad_at + 260] = b"\x5a" * 60  # inside the compressed payload
    bad = tmp_path / "bad.bag"
    bad.write_bytes(bytes(data))
    with pytest.raises(IngestError, match=f"chunk at byte {bad_at}"):
        ingest([bad], tmp_path / "ds", synth.opts())
    s = ingest([bad], tmp_path / "ds", synth.opts(salvage=True))
    info = Dataset.open(tmp_path / "ds").info
    assert [d["offset"] for d in info["salvage"]["damage"]] == [bad_at]
    assert 0 < s.frames < 20  # later chunks were still read


def test_truncated_mcap(logs, tmp_path):
    data = logs["mcap_ros2"].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(IngestError, match=r"cut\.mcap: truncated or corrupt.*readable up to byte \d+"):
        ingest([cut], tmp_path / "ds", synth.opts())
    s = ingest([cut], tmp_path / "ds", synth.opts(salvage=True))
    assert 0 < s.frames < 20 and s.lost_bytes > 0


def test_corrupt_fixture_chunk_fails_with_its_offset(thirdparty, tmp_path):
    data = bytearray((thirdparty / "evo" / "nav2_turtlebot.mcap").read_bytes())
    data[200000:200100] = b"\xff" * 100
    p = tmp_path / "c.mcap"
    p.write_bytes(bytes(data))
    with pytest.raises(IngestError, match=r"c\.mcap: chunk at byte \d+ cannot be decompressed"):
        ingest([p], tmp_path / "ds", synth.opts())
    with pytest.raises(IngestError, match="nothing could be salvaged"):  # its one chunk holds every message
        ingest([p], tmp_path / "ds", synth.opts(salvage=True))
    assert not (tmp_path / "ds").exists()


def test_unindexed_ros1_bag(logs, tmp_path):
    from toolkit.ingest.ros1 import Ros1Bag

    src = logs["ros1"]
    bag = Ros1Bag(src)
    data = bytearray(src.read_bytes()[: bag.index_pos])  # what a killed recorder leaves
    i = data.index(b"index_pos=") + len(b"index_pos=")
    data[i : i + 8] = struct.pack("<Q", 0)
    p = tmp_path / "unindexed.bag"
    p.write_bytes(bytes(data))
    with pytest.raises(IngestError, match="not indexed.*rosbag reindex.*--salvage"):
        ingest([p], tmp_path / "ds", synth.opts())
    s = ingest([p], tmp_path / "ds", synth.opts(salvage=True))
    assert s.frames == 20 and s.lost_bytes == 0


def test_empty_bag(tmp_path):
    from rosbags.rosbag1 import Writer

    p = tmp_path / "empty.bag"
    with Writer(p):
        pass
    with pytest.raises(IngestError, match="empty.bag: the log is empty"):
        ingest([p], tmp_path / "ds", synth.opts())
    z = tmp_path / "zero.bag"
    z.write_bytes(b"")
    with pytest.raises(IngestError, match="0 bytes"):
        ingest([z], tmp_path / "ds", synth.opts())


def test_no_needed_roles_lists_topics(thirdparty, tmp_path):
    for storage in ("talker_mcap", "talker_sqlite3"):
        with pytest.raises(IngestError) as e:
            ingest([thirdparty / "rosbag2" / storage], tmp_path / "ds", synth.opts())
        msg = str(e.value)
        assert "none of the roles" in msg and "/topic (std_msgs/msg/String)" in msg and "--topic" in msg


def test_talker_bags_ingest_with_a_mapped_role(thirdparty, tmp_path):
    got = {}
    for storage in ("talker_mcap", "talker_sqlite3"):
        ingest([thirdparty / "rosbag2" / storage], tmp_path / storage, synth.opts(topics={"instruction": "/topic"}, allow_empty=True))
        got[storage] = Dataset.open(tmp_path / storage).instructions()
    assert len(got["talker_mcap"]) == 10 and got["talker_mcap"] == got["talker_sqlite3"]
    assert got["talker_mcap"][0][1] == "Hello, world! 0"


def test_malformed_image_is_skipped_and_counted(thirdparty, logs, tmp_path):
    p = synth.write_ros1(tmp_path / "bad.bag", bad_image_at=4)[0]
    s = ingest([p], tmp_path / "ds", synth.opts())
    info = Dataset.open(tmp_path / "ds").info
    assert s.frames == 19 and info["skipped"]["rgb"] == {"bad_size": 1}
    assert info["streams"]["rgb"]["skipped"] == {"bad_size": 1}
    # the rosbags-rs fixture: its Image claims 640x480 rgb8 but carries 30 bytes
    rs = thirdparty / "rosbags-rs" / "test_bag_mcap"
    with pytest.raises(IngestError, match="role rgb is ambiguous.*compressed_image.*sensor_msgs/image"):
        ingest([rs], tmp_path / "rs", synth.opts())
    with pytest.raises(IngestError, match="every camera message of /test/sensor_msgs/image was skipped"):
        ingest([rs], tmp_path / "rs", synth.opts(topics={"rgb": "/test/sensor_msgs/image"}, allow_empty=False))
    s = ingest([rs], tmp_path / "rs", synth.opts(topics={"rgb": "/test/sensor_msgs/image"}, allow_empty=True))
    info = Dataset.open(tmp_path / "rs").info
    assert info["skipped"]["rgb"] == {"bad_size": 2}
    assert info["profile"]["roles"]["odometry"]["how"] == "auto"
    assert info["streams"]["odometry"]["rows"] == 2 and info["streams"]["scan"]["rows"] == 2


def test_out_of_order_duplicates_and_jumps_are_reported(tmp_path, monkeypatch):
    _b, msgs = synth.messages(1)
    # swap two camera frames' stamps, duplicate one, and add a 5 s jump back in odometry
    cams = [i for i, m in enumerate(msgs) if m[0] == "/camera/color/image_raw"]
    a, b = msgs[cams[3]][3], msgs[cams[4]][3]
    a.header.stamp, b.header.stamp = b.header.stamp, a.header.stamp
    msgs[cams[8]][3].header.stamp = msgs[cams[7]][3].header.stamp
    odo = [i for i, m in enumerate(msgs) if m[0] == "/odometry/filtered"]
    st = msgs[odo[60]][3].header.stamp
    msgs[odo[60]][3].header.stamp = type(st)(sec=st.sec - 5, nanosec=st.nanosec)
    monkeypatch.setattr(synth, "messages", lambda ros, **kw: (_b, msgs))
    p = synth.write_ros1(tmp_path / "odd.bag")[0]
    s = ingest([p], tmp_path / "ds", synth.opts())
    info = Dataset.open(tmp_path / "ds").info
    rgb = info["streams"]["rgb"]["stamps"]
    assert rgb["out_of_order"] == 1 and rgb["duplicates"] == 1
    assert info["streams"]["odometry"]["stamps"]["backward_jumps"] == 1
    notes = " ".join(info["clocks"]["notes"])
    assert "rgb: 1 header stamps out of order" in notes and "rgb: 1 duplicated" in notes
    assert s.dropped["duplicate_stamp"] == 1 and s.frames == 19
    st = pq.read_table(tmp_path / "ds" / "frames.parquet").column("stamp_ns").to_numpy()
    assert (np.diff(st) > 0).all()  # the index is in stamp order whatever the arrival order


def test_sim_time_header_stamps_detected(thirdparty, tmp_path):
    s = ingest([thirdparty / "evo" / "nav2_turtlebot.mcap"], tmp_path / "ds", synth.opts(allow_empty=True))
    info = Dataset.open(tmp_path / "ds").info
    assert s.frames == 0 and info["streams"]["odometry"]["rows"] == 2639
    off = info["clocks"]["log_minus_header_ns"]["odometry"]
    assert off > 1e18  # epoch log time, ~928 s header stamps
    assert any("another clock" in n for n in info["clocks"]["notes"])
    assert 900e9 < info["start_ns"] < 1000e9  # the dataset's times are in the header clock


def test_every_thirdparty_fixture(thirdparty, tmp_path):
    a = ingest([thirdparty / "rosbagjs" / "example.bag"], tmp_path / "plain", synth.opts())
    b = ingest([thirdparty / "rosbagjs" / "example-lz4.bag"], tmp_path / "lz4", synth.opts())
    ta = pq.read_table(tmp_path / "plain" / "data" / "tf.parquet")
    tb = pq.read_table(tmp_path / "lz4" / "data" / "tf.parquet")
    assert ta.num_rows > 1000 and ta.equals(tb)  # LZ4 equals plain, message by message
    assert a.messages == b.messages
    info = Dataset.open(tmp_path / "plain").info
    assert info["profile"]["roles"]["tf"]["type"] == "tf/msg/tfMessage"
    ingest([thirdparty / "evo" / "tf_example.bag"], tmp_path / "evo", synth.opts())
    tf = pq.read_table(tmp_path / "evo" / "data" / "tf.parquet")
    assert {"base_footprint", "base_link"} <= set(tf.column("child_frame_id").to_pylist())


def test_custom_type_needed_vs_not_needed(tmp_path):
    from mcap.writer import Writer

    _b, msgs = synth.messages(1, duration_s=0.2)
    p = tmp_path / "custom.mcap"
    with open(p, "wb") as f:
        w = Writer(f)
        w.start(profile="ros1", library="test")
        text, _ = _b.ts.generate_msgdef("nav_msgs/msg/Odometry", ros_version=1)
        s_odo = w.register_schema(name="nav_msgs/Odometry", encoding="ros1msg", data=text.encode())
        c_odo = w.register_channel(topic="/odometry/filtered", message_encoding="ros1", schema_id=s_odo)
        # schemas that name a type but carry no definition: a custom type, and ROS1's tf/tfMessage
        s_giz = w.register_schema(name="acme_msgs/Gizmo", encoding="ros1msg", data=b"")
        c_giz = w.register_channel(topic="/gizmo", message_encoding="ros1", schema_id=s_giz)
        s_tf = w.register_schema(name="tf/tfMessage", encoding="ros1msg", data=b"")
        c_tf = w.register_channel(topic="/tf", message_encoding="ros1", schema_id=s_tf)
        for topic, typ, t, msg in msgs:
            if topic == "/odometry/filtered":
                w.add_message(channel_id=c_odo, log_time=t, publish_time=t, data=bytes(_b.ts.serialize_ros1(msg, typ)))
            if topic == "/tf":
                w.add_message(channel_id=c_tf, log_time=t, publish_time=t, data=bytes(_b.ts.serialize_ros1(msg, typ)))
        w.add_message(channel_id=c_giz, log_time=synth.T0, publish_time=synth.T0, data=b"\x05\x00\x00\x00")
        w.finish()
    with pytest.raises(IngestError, match="topic /tf has type tf/msg/tfMessage, which the file does not define"):
        ingest([p], tmp_path / "ds", synth.opts())
    s = ingest([p], tmp_path / "ds", synth.opts(topics={"tf": None}))  # /gizmo is never needed: no error
    assert s.messages == 11
    assert Dataset.open(tmp_path / "ds").info["topics"]["/gizmo"]["type"] == "acme_msgs/msg/Gizmo"


def test_refuses_to_overwrite_without_force(logs, tmp_path):
    out = tmp_path / "ds"
    ingest([logs["ros1"]], out, synth.opts())
    with pytest.raises(IngestError, match="already exists; pass --force"):
        ingest([logs["ros1"]], out, synth.opts())
    ingest([logs["ros1_lz4"]], out, synth.opts(force=True))
    assert Dataset.open(out).info["sources"][0]["file"].endswith("lz4.bag")
    assert _siblings(out) == ["ds"]
    other = tmp_path / "notes"
    other.mkdir()
    (other / "x.txt").write_text("mine")
    with pytest.raises(IngestError, match="not an aptk dataset"):
        ingest([logs["ros1"]], other, synth.opts(force=True))
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(IngestError, match="not a directory"):
        ingest([logs["ros1"]], f, synth.opts(force=True))
    with pytest.raises(IngestError, match="would overwrite the input"):
        ingest([logs["ros2_mcap"]], logs["ros2_mcap"], synth.opts(force=True))
    nested = tmp_path / "a" / "b" / "c"
    ingest([logs["ros1"]], nested, synth.opts())
    assert Dataset.open(nested)


def test_interrupt_leaves_nothing_and_rerun_starts_clean(logs, tmp_path, monkeypatch):
    from toolkit.ingest import convert

    out = tmp_path / "ds"
    calls = {"n": 0}
    real = convert.odometry_row

    def boom(msg):
        calls["n"] += 1
        if calls["n"] == 30:
            raise KeyboardInterrupt
        return real(msg)

    monkeypatch.setattr(convert, "odometry_row", boom)
    with pytest.raises(KeyboardInterrupt):
        ingest([logs["ros1"]], out, synth.opts())
    assert _siblings(out) == []
    monkeypatch.setattr(convert, "odometry_row", real)
    # a kill -9 leaves a temporary sibling behind; the next run removes it (its process is gone)
    stale = tmp_path / ".ds.partial-999999999"
    stale.mkdir()
    (stale / "junk").write_text("x")
    ingest([logs["ros1"]], out, synth.opts())
    assert _siblings(out) == ["ds"]


def test_sigterm_of_the_cli_leaves_no_output(tmp_path):
    # a long enough log that the process is still working when the signal arrives
    p = synth.write_ros1(tmp_path / "long.bag", duration_s=30.0)[0]
    out = tmp_path / "ds"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "toolkit", "ingest", str(p), "--out", str(out), "--quiet"],
                            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 60
    while time.time() < deadline and not list(tmp_path.glob(".ds.partial-*")):
        time.sleep(0.02)
    assert list(tmp_path.glob(".ds.partial-*")), "the ingest never started writing"
    proc.send_signal(signal.SIGTERM)
    _o, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and b"interrupted" in err
    assert _siblings(out) == []
