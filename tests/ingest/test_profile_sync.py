"""Topic profiles (roles, overrides, auto-detection, ambiguity) and the sync maths (TF, interpolation, drops)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import synth
from toolkit.dataset import Dataset
from toolkit.errors import IngestError
from toolkit.ingest.core import ingest
from toolkit.ingest.profile import load_profile, parse_overrides, resolve_roles
from toolkit.ingest.sync import MS, SyncPolicy, TfBuffer, compose, sample
from toolkit.transforms import Transform, quat_from_yaw

HUSKY = load_profile("husky")


def test_profile_roles_first_present_wins():
    topics = {"/camera/color/image_raw/compressed": "sensor_msgs/msg/CompressedImage",
              "/camera/color/image_raw": "sensor_msgs/msg/Image", "/odom": "nav_msgs/msg/Odometry"}
    r = resolve_roles(topics, HUSKY)
    assert r["rgb"].topic == "/camera/color/image_raw" and r["rgb"].how == "profile"
    assert r["odometry"].topic == "/odom"


def test_auto_detection_and_ambiguity():
    topics = {"/cam/rgb": "sensor_msgs/msg/Image", "/cam/depth": "sensor_msgs/msg/Image",
              "/my/odom": "nav_msgs/msg/Odometry", "/chatter": "std_msgs/msg/String"}
    r = resolve_roles(topics, HUSKY)
    assert (r["rgb"].topic, r["rgb"].how) == ("/cam/rgb", "auto")
    assert r["depth"].topic == "/cam/depth" and "instruction" not in r  # String is never guessed
    topics["/cam2/rgb"] = "sensor_msgs/msg/Image"
    with pytest.raises(IngestError) as e:
        resolve_roles(topics, HUSKY)
    assert "role rgb is ambiguous" in str(e.value) and "/cam/rgb" in str(e.value) and "/cam2/rgb" in str(e.value)
    r = resolve_roles(topics, HUSKY, parse_overrides(["rgb=/cam2/rgb", "instruction=/chatter"]))
    assert r["rgb"].how == "override" and r["instruction"].topic == "/chatter"


def test_override_errors():
    topics = {"/a": "nav_msgs/msg/Odometry"}
    with pytest.raises(IngestError, match="no topic /b; topics present: /a"):
        resolve_roles(topics, HUSKY, {"odometry": "/b"})
    with pytest.raises(IngestError, match="its type is nav_msgs/msg/Odometry, but role rgb reads"):
        resolve_roles(topics, HUSKY, {"rgb": "/a"})
    with pytest.raises(IngestError, match="expected ROLE=/topic"):
        parse_overrides(["camera:/x"])
    with pytest.raises(IngestError, match="bundled profiles are husky"):
        load_profile("nosuch")


def test_custom_profile_file(tmp_path, logs):
    p = tmp_path / "p.yaml"
    p.write_text("name: mine\nroles:\n  rgb: [/camera/color/image_raw]\n  tf: /tf\n  tf_static: [/tf_static]\n")
    s = ingest([logs["ros1"]], tmp_path / "ds", synth.opts(profile=p, topics={"depth": None, "odometry": None}))
    info = Dataset.open(tmp_path / "ds").info
    assert info["profile"]["name"] == "mine" and "depth" not in info["profile"]["roles"]
    assert s.frames == 20  # no depth and no odometry stream: frames need only the TF pose
    bad = tmp_path / "bad.yaml"
    bad.write_text("roles:\n  lidar: [/scan]\n")
    with pytest.raises(IngestError, match="unknown role 'lidar'"):
        load_profile(bad)


def test_sample_interpolates_translation_and_rotation():
    st = np.array([0, 100], np.int64)
    poses = np.array([[0, 0, 0, *quat_from_yaw(0.0)], [2, 0, 0, *quat_from_yaw(math.pi / 2)]], float)
    p, skew = sample(st, poses, np.array([25, 100, 150], np.int64))
    assert p[0, 0] == pytest.approx(0.5) and Transform.from_pose7(p[0]).yaw == pytest.approx(math.pi / 8)
    assert skew.tolist() == [25, 0, 50]  # outside the samples: the last one held
    assert p[2, 0] == pytest.approx(2.0)
    p2, _ = sample(st, poses, np.array([25], np.int64), interpolate=False)
    assert p2[0, 0] == 0.0


def test_compose_matches_transforms_module():
    a = Transform((1.0, 2.0, 3.0), quat_from_yaw(0.7))
    b = Transform((0.5, -1.0, 0.2), (0.1, 0.2, 0.3, 0.9))
    b = Transform(b.translation, tuple(np.array(b.rotation) / np.linalg.norm(b.rotation)))
    got = compose(np.array([a.as_pose7()]), np.array([b.as_pose7()]))[0]
    want = (a @ b).as_pose7()
    assert np.allclose(got[:3], want[:3]) and abs(abs(np.dot(got[3:], want[3:])) - 1) < 1e-12


def test_tf_buffer_chain_static_and_dynamic():
    child = ["odom", "base_link", "base_link", "cam"]
    parent = ["map", "odom", "odom", "base_link"]
    st = np.array([0, 0, 1000, 0], np.int64)
    poses = np.array([[1, 0, 0, 0, 0, 0, 1], [0, 0, 0, 0, 0, 0, 1], [10, 0, 0, 0, 0, 0, 1], [0, 0, 1, 0, 0, 0, 1]], float)
    buf = TfBuffer(child, parent, st, poses, np.array([True, False, False, True]))
    assert buf.chain("cam") == ["cam", "base_link", "odom", "map"] and buf.root_of("cam") == "map"
    pose, skew = buf.lookup("map", "cam", np.array([500], np.int64))
    assert pose[0, :3].tolist() == pytest.approx([6.0, 0.0, 1.0]) and skew[0] == 500
    assert buf.lookup("map", "nowhere", np.array([0])) is None


def test_drop_policy_counts_missing_partners(tmp_path, monkeypatch):
    _b, msgs = synth.messages(1)
    depth = [i for i, m in enumerate(msgs) if m[0] == "/camera/aligned_depth_to_color/image_raw"]
    for i in sorted(depth[5:8], reverse=True):  # three frames lose their depth partner
        del msgs[i]
    monkeypatch.setattr(synth, "messages", lambda ros, **kw: (_b, msgs))
    p = synth.write_ros1(tmp_path / "d.bag")[0]
    s = ingest([p], tmp_path / "ds", synth.opts())
    assert s.frames == 17 and s.dropped == {"depth_skew": 3}
    info = Dataset.open(tmp_path / "ds").info
    assert info["sync"]["dropped"] == {"depth_skew": 3}
    assert info["sync"]["policy"]["max_depth_skew_ns"] == 20 * MS
    loose = SyncPolicy(max_depth_skew_ns=250 * MS)
    s = ingest([p], tmp_path / "ds2", synth.opts(policy=loose))
    assert s.frames == 20 and Dataset.open(tmp_path / "ds2").info["sync"]["skew"]["depth"]["max_ns"] == 200 * MS
    tight = SyncPolicy(max_pose_skew_ns=5 * MS, max_depth_skew_ns=250 * MS)  # camera is 7 ms from every TF sample
    with pytest.raises(IngestError, match="all 20 RGB messages were dropped"):  # an empty dataset is refused...
        ingest([p], tmp_path / "ds3", synth.opts(policy=tight, allow_empty=False))
    assert not (tmp_path / "ds3").exists()
    s = ingest([p], tmp_path / "ds3", synth.opts(policy=tight, allow_empty=True))  # ...unless asked for
    assert s.frames == 0 and s.dropped["odom_skew"] == 20


def test_sample_at_one_time_is_bit_identical_to_the_vectorized_path():
    """The one-time fast path (Python floats, the live frame assembly's case) gives the same bits as
    the numpy path, which a query of two times takes: poses of any scale, near-linear and wide slerps
    (the latter left to numpy), times inside, before and after the samples, and one-sample series."""
    rng = np.random.default_rng(7)
    fast = 0
    for k in range(3000):
        n = int(rng.integers(1, 5))
        stamps = np.sort(rng.choice(10**9, size=n, replace=False)).astype(np.int64)
        poses = rng.normal(size=(n, 7)) * rng.uniform(0.01, 50.0)
        if k % 2:  # small rotations between samples: the near-linear slerp the fast path takes
            poses[:, 3:] = poses[0, 3:] + rng.normal(size=(n, 4)) * 1e-3
        t = int(rng.integers(-10**8, 11 * 10**8))
        for interp in (True, False):
            one, sk1 = sample(stamps, poses, np.array([t], np.int64), interp)
            both, sk2 = sample(stamps, poses, np.array([t, t], np.int64), interp)
            assert one.shape == (1, 7) and one.dtype == np.float64 and sk1.dtype == np.int64
            assert one[0].tobytes() == both[0].tobytes() and sk1[0] == sk2[0], (k, interp)
        fast += n > 1
    assert fast > 1000


def test_tf_buffer_from_edges_looks_up_as_the_constructor_does():
    rng = np.random.default_rng(3)
    st = np.array([100, 200], np.int64)
    moving = rng.normal(size=(2, 7))
    fixed = rng.normal(size=(1, 7))
    built = TfBuffer(["odom", "odom", "cam"], ["map", "map", "odom"], np.array([100, 200, 0], np.int64),
                     np.vstack([moving, fixed]), np.array([False, False, True]))
    given = TfBuffer.from_edges({"odom": ("map", False, st, moving), "cam": ("odom", True, np.zeros(1, np.int64), fixed)})
    for t in (50, 150, 250):
        tt = np.array([t], np.int64)
        a, b = built.lookup("map", "cam", tt), given.lookup("map", "cam", tt)
        assert a[0].tobytes() == b[0].tobytes() and a[1].tolist() == b[1].tolist()
