import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from toolkit.sim.camera import default_intrinsics, static_tf_chain
from toolkit.sim.record import parse_instruction, parse_route, record_run, RouteSpec
from toolkit.errors import ConfigError
from toolkit.transforms import Transform


EXPECTED_TYPES = {
    "/camera/color/image_raw": "sensor_msgs/msg/Image",
    "/camera/aligned_depth_to_color/image_raw": "sensor_msgs/msg/Image",
    "/camera/color/camera_info": "sensor_msgs/msg/CameraInfo",
    "/odometry/filtered": "nav_msgs/msg/Odometry",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/scan": "sensor_msgs/msg/LaserScan",
    "/instruction": "std_msgs/msg/String",
    "/sim/ground_truth": "std_msgs/msg/String",
    "/sim/world": "std_msgs/msg/String",
}
RATES = {"/camera/color/image_raw": 15.0, "/camera/aligned_depth_to_color/image_raw": 15.0, "/odometry/filtered": 50.0, "/scan": 40.0}


def _read(path):
    """topic -> list of (log_ns, msg) through rosbags' AnyReader."""
    out: dict[str, list] = {}
    with AnyReader([Path(path)]) as r:
        types = {c.topic: c.msgtype for c in r.connections}
        for c, t, raw in r.messages():
            out.setdefault(c.topic, []).append((t, r.deserialize(raw, c.msgtype)))
    return types, out


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


@pytest.fixture(scope="module")
def ros1(recordings):
    return _read(recordings["ros1"][0])


@pytest.mark.parametrize("fmt", ["ros1", "ros2-mcap", "mcap"])
def test_anyreader_opens_every_format_with_the_right_topics(recordings, fmt):
    path, summary = recordings[fmt]
    types, msgs = _read(path)
    assert types == EXPECTED_TYPES
    frames = summary.frames
    assert frames == 19  # 1.23 s at 15 Hz, from t = 0
    for topic in ("/camera/color/image_raw", "/camera/aligned_depth_to_color/image_raw", "/camera/color/camera_info", "/sim/ground_truth"):
        assert len(msgs[topic]) == frames
    assert len(msgs["/tf_static"]) == 1 and len(msgs["/sim/world"]) == 1
    assert len(msgs["/odometry/filtered"]) == 62 and len(msgs["/scan"]) == 50
    assert summary.messages == {t: len(v) for t, v in msgs.items()}


def test_rates_and_jitter(ros1):
    _, msgs = ros1
    for topic, hz in RATES.items():
        stamps = np.array([_stamp(m) for _, m in msgs[topic]])
        dt = np.diff(stamps) / 1e9
        assert np.median(dt) == pytest.approx(1 / hz, rel=0.03), topic
        assert dt.std() > 0  # header stamps carry small jitter
        assert np.all(np.abs(dt - 1 / hz) < 0.01)  # ... and only small


def test_log_time_order_and_latency(ros1, recordings):
    _, msgs = ros1
    for topic, items in msgs.items():
        if topic.startswith("/camera") or topic in ("/scan", "/odometry/filtered"):
            for log_ns, m in items:
                assert 0 <= log_ns - _stamp(m) < 50_000_000
    from mcap.reader import make_reader

    with open(recordings["mcap"][0], "rb") as f:
        times = [m.log_time for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    assert times == sorted(times)


def test_mcap_reader_decodes_ros2_schemas(recordings):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    for path in (recordings["mcap"][0], next(Path(recordings["ros2-mcap"][0]).glob("*.mcap"))):
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            topics = {}
            for schema, channel, message, decoded in reader.iter_decoded_messages():
                topics[channel.topic] = schema.name
                if channel.topic == "/camera/color/camera_info":
                    assert decoded.k[0] == pytest.approx(default_intrinsics(160, 120).fx)
            assert topics["/camera/color/image_raw"] == "sensor_msgs/msg/Image"
            assert reader.get_summary().statistics.message_count == sum(recordings["mcap"][1].messages.values())


def test_images_depth_and_info(ros1):
    _, msgs = ros1
    img = msgs["/camera/color/image_raw"][5][1]
    assert (img.encoding, img.height, img.width, img.step) == ("rgb8", 120, 160, 480)
    dep = msgs["/camera/aligned_depth_to_color/image_raw"][5][1]
    assert (dep.encoding, dep.step) == ("16UC1", 320)
    mm = np.frombuffer(dep.data.tobytes(), np.uint16)
    valid = mm[mm > 0]
    assert valid.size > 0.5 * mm.size and 300 < np.median(valid) < 4500  # millimetres within the 4.5 m range
    assert _stamp(img) == _stamp(dep)
    info = msgs["/camera/color/camera_info"][5][1]
    k = default_intrinsics(160, 120)
    assert list(info.K[[0, 2, 4, 5]]) == pytest.approx([k.fx, k.cx, k.fy, k.cy])
    assert info.header.frame_id == img.header.frame_id == "camera_color_optical_frame"


def _tf_lookup(msgs):
    static = {t.child_frame_id: (t.header.frame_id, t.transform) for t in msgs["/tf_static"][0][1].transforms}
    dynamic = {}
    for _, m in msgs["/tf"]:
        for t in m.transforms:
            dynamic[(t.child_frame_id, _stamp(t))] = (t.header.frame_id, t.transform)
    return static, dynamic


def _tf(t) -> Transform:
    return Transform((t.translation.x, t.translation.y, t.translation.z), (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w))


def test_tf_chain_gives_the_simulators_camera_pose(ros1):
    """map -> odom -> base_link -> ur5 -> wrist -> camera optical from the messages equals the truth within 1e-6."""
    _, msgs = ros1
    static, dynamic = _tf_lookup(msgs)
    assert [c for _, c, _ in static_tf_chain()] == list(static)
    tf_stamps = [_stamp(m.transforms[0]) for _, m in msgs["/tf"]]
    assert len(set(tf_stamps)) == len(tf_stamps)  # one /tf per stamp
    gts = [json.loads(m.data) for _, m in msgs["/sim/ground_truth"]]
    rgb_stamps = [_stamp(m) for _, m in msgs["/camera/color/image_raw"]]
    assert [g["stamp_ns"] for g in gts] == rgb_stamps
    for g in gts:
        stamp = g["stamp_ns"]
        frame, pose = "camera_color_optical_frame", Transform()
        while frame != "map":
            if frame in static:
                parent, t = static[frame]
            else:
                parent, t = dynamic[(frame, stamp)]
            pose = _tf(t) @ pose
            frame = parent
        truth = Transform.from_pose7(g["camera_pose"])
        assert np.allclose(pose.matrix(), truth.matrix(), atol=1e-6)
        base = _tf(dynamic[("odom", stamp)][1]) @ _tf(dynamic[("base_link", stamp)][1])
        assert np.allclose(base.matrix(), Transform.from_pose7(g["robot_pose"]).matrix(), atol=1e-6)


def test_ground_truth_and_world_payloads(ros1, indoor):
    _, msgs = ros1
    w = json.loads(msgs["/sim/world"][0][1].data)
    assert w["spec"]["name"] == "indoor-controlled"
    assert len(w["objects"]) == 24
    assert ["ball_1", "inside", "box_ball"] in w["relations"]
    gt = json.loads(msgs["/sim/ground_truth"][0][1].data)
    assert set(gt) == {"stamp_ns", "robot_pose", "camera_pose", "visible"}
    vis = {v["id"]: v for v in gt["visible"]}
    assert "box_near" in vis and "ball_1" not in vis  # the start view: the nearer box, not the ball
    assert vis["box_near"]["class"] == "box" and len(vis["box_near"]["box"]) == 4 and vis["box_near"]["pixels"] > 0
    texts = [m.data for _, m in msgs.get("/instruction", [])]
    assert texts == []  # the first instruction is at t = 2 s, after this 1.23 s run


@pytest.mark.parametrize("fmt", ["ros1", "mcap", "ros2-mcap"])
def test_same_seed_byte_identical(tmp_path, indoor, recordings, short, fmt):
    path = tmp_path / recordings[fmt][0].name  # same name: a ROS 2 bag's metadata names its storage file
    record_run(indoor, path, fmt=fmt, **short)

    def digest(p: Path):
        p = Path(p)
        files = sorted(p.iterdir()) if p.is_dir() else [p]
        return [(f.name, hashlib.sha256(f.read_bytes()).hexdigest()) for f in files]

    assert digest(path) == digest(recordings[fmt][0])


def test_other_seed_differs_and_compressed_jpeg(tmp_path, indoor, recordings, short):
    a = tmp_path / "s4.bag"
    record_run(indoor, a, fmt="ros1", **{**short, "seed": 4, "duration_s": 0.3})
    b = tmp_path / "s3.bag"
    record_run(indoor, b, fmt="ros1", **{**short, "duration_s": 0.3})
    assert a.read_bytes() != b.read_bytes()
    c = tmp_path / "c.bag"
    s = record_run(indoor, c, fmt="ros1", compressed=True, instructions=[(0.1, "go to the chair")], **{**short, "duration_s": 0.3})
    types, msgs = _read(c)
    assert types["/camera/color/image_raw/compressed"] == "sensor_msgs/msg/CompressedImage"
    assert "/camera/color/image_raw" not in types
    import cv2

    m = msgs["/camera/color/image_raw/compressed"][0][1]
    assert m.format.startswith("rgb8; jpeg")
    assert cv2.imdecode(m.data, cv2.IMREAD_COLOR).shape == (120, 160, 3)
    assert [x.data for _, x in msgs["/instruction"]] == ["go to the chair"]
    assert s.bytes < b.stat().st_size


def test_default_route_ends_beside_the_balls_box(tmp_path, indoor):
    s = record_run(indoor, tmp_path / "full.bag", fmt="mcap", width=32, height=24, camera_hz=2.0, lidar_hz=2.0, quiet=True)
    assert s.route_completed and not s.collided
    box = indoor.object("box_ball").position
    assert np.hypot(s.final_pose[0] - box[0], s.final_pose[1] - box[1]) < 1.9
    assert s.duration_s >= indoor.instructions[-1].t_s  # the run lasts past the last instruction


def test_route_and_instruction_parsing(tmp_path):
    assert parse_route("1,2;3,4.5") == RouteSpec(waypoints=((1.0, 2.0), (3.0, 4.5)))
    assert parse_route("teleop:0.5,0,2;0,1,1").teleop == ((0.5, 0.0, 2.0), (0.0, 1.0, 1.0))
    f = tmp_path / "r.yaml"
    f.write_text("waypoints: [[1, 2], [3, 4]]\n")
    assert parse_route(str(f)).waypoints == ((1.0, 2.0), (3.0, 4.0))
    with pytest.raises(ConfigError, match="item 2"):
        parse_route("1,2;3")
    assert parse_instruction("t=2.5:go to the chair").text == "go to the chair"
    with pytest.raises(ConfigError, match="t=SECONDS:text"):
        parse_instruction("go to the chair")


def test_blocked_route_gives_up_instead_of_running_forever(tmp_path, indoor):
    route = RouteSpec(waypoints=((9.5, 2.0),))  # behind a wall across the room: unreachable
    from toolkit.sim.world import parse_world_text

    w = parse_world_text(
        "name: w\nenvironment: indoor\nbounds: {min: [0, 0], max: [10, 4]}\nrobot_start: {x: 1, y: 2}\n"
        "obstacles:\n  - {id: e, type: wall, from: [4, 0], to: [4, 4], thickness: 0.1, height: 1}\nobjects: []\n", "w.yaml")
    s = record_run(w, tmp_path / "b.mcap", fmt="mcap", route=route, width=32, height=24, camera_hz=2.0, lidar_hz=2.0, quiet=True)
    assert s.collided and not s.route_completed
    assert s.final_pose[0] < 4.0 - 0.05 - 0.49
    assert s.duration_s < 15
