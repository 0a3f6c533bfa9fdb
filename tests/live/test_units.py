"""Unit tests of the live pieces that need no second process: keys, CDR, frame assembly, limits."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from toolkit.errors import ConfigError
from toolkit.live.codec import Codec, Undecodable
from toolkit.live.frames import Latest
from toolkit.live.safety import Limits, clamp
from toolkit.live.topics import key_of
from toolkit.live.transport import check_endpoint
from toolkit.sim import camera as cam
from toolkit.sim.messages_ros import CAMERA_INFO, IMAGE, ODOMETRY, SCAN, TF
from toolkit.sim.record import TOPIC_DEPTH, TOPIC_INFO, TOPIC_ODOM, TOPIC_RGB, TOPIC_SCAN, TOPIC_TF, TOPIC_TF_STATIC
from toolkit.live.topics import BOOL, CLOCK, TOPIC_CLOCK, TOPIC_ESTOP, TWIST
from toolkit.messages import LaserScan
from toolkit.transforms import Transform

T0 = 1_600_000_000_000_000_000
MS = 1_000_000


def test_keys_follow_the_bridge_layout():
    assert key_of("/camera/color/image_raw") == "camera/color/image_raw"
    assert key_of("/cmd_vel", "/husky1") == "husky1/cmd_vel"
    assert key_of("/cmd_vel", "husky1/") == "husky1/cmd_vel"
    with pytest.raises(ConfigError):
        key_of("cmd_vel")
    with pytest.raises(ConfigError):
        key_of("/cmd_vel", "/a*")
    assert check_endpoint("tcp/127.0.0.1:7447", "--listen") == "tcp/127.0.0.1:7447"
    with pytest.raises(ConfigError, match="--connect"):
        check_endpoint("127.0.0.1:7447", "--connect")


def test_cdr_round_trip_and_damage_is_counted_by_reason():
    c = Codec()
    data = c.encode(c.twist(0.4, -0.2), TWIST)
    assert data[:4] == b"\x00\x01\x00\x00"  # CDR little endian encapsulation, as DDS sends it
    m = c.decode(data, TWIST)
    assert (m.linear.x, m.angular.z) == (0.4, -0.2)
    with pytest.raises(Undecodable) as e:
        c.decode(data[:20], TWIST)
    assert e.value.reason == "corrupt_cdr"
    with pytest.raises(Undecodable) as e:
        c.decode(b"\x07\x07" + data[2:], TWIST)
    assert e.value.reason == "bad_header"
    with pytest.raises(Undecodable) as e:
        c.decode(data, "nosuch_msgs/msg/Thing")
    assert e.value.reason == "unknown_type"


def _feed_frame(L: Latest, c: Codec, t: int, base: Transform, rgb: np.ndarray, depth_mm: np.ndarray) -> None:
    M = c.msgs
    put = L.on_message
    put(TOPIC_CLOCK, c.encode(c.clock(t), CLOCK))
    put(TOPIC_TF_STATIC, c.encode(M.tf([(t, p, ch, tf) for p, ch, tf in cam.static_tf_chain()]), TF))
    put(TOPIC_TF, c.encode(M.tf([(t, "map", "odom", Transform()), (t, "odom", "base_link", base)]), TF))
    put(TOPIC_INFO, c.encode(M.camera_info(t, cam.OPTICAL_FRAME, cam.default_intrinsics(32, 24)), CAMERA_INFO))
    put(TOPIC_DEPTH, c.encode(M.image(t, cam.OPTICAL_FRAME, depth_mm, "16UC1", TOPIC_DEPTH), IMAGE))
    put(TOPIC_RGB, c.encode(M.image(t, cam.OPTICAL_FRAME, rgb, "rgb8", TOPIC_RGB), IMAGE))


def test_newest_frame_wins_with_its_partners_and_bad_input_is_skipped():
    c, M = Codec(), Codec().msgs
    L = Latest(c)
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, (24, 32, 3), dtype=np.uint8)
    depth = rng.integers(0, 5000, (24, 32), dtype=np.uint16)
    base = Transform.from_xy_yaw(1.0, 2.0, 0.5)
    scan = LaserScan(T0 - 20 * MS, -1.0, 0.5, 0.1, 30.0, np.ones(5, np.float32))
    L.on_message(TOPIC_SCAN, c.encode(M.scan(scan, cam.LASER_FRAME, 0.025), SCAN))
    L.on_message(TOPIC_ODOM, c.encode(M.odometry(T0 - 15 * MS, base, 0.0, 0.0), ODOMETRY))
    _feed_frame(L, c, T0, base, rgb, depth)
    assert L.take() is None  # the scan after the stamp (25 ms after the one 20 ms before it) may be nearer: not there yet
    L.on_message(TOPIC_ODOM, c.encode(M.odometry(T0 + 5 * MS, base, 0.0, 0.0), ODOMETRY))
    scan = LaserScan(T0 + 3 * MS, -1.0, 0.5, 0.1, 30.0, np.ones(5, np.float32))
    L.on_message(TOPIC_SCAN, c.encode(M.scan(scan, cam.LASER_FRAME, 0.025), SCAN))
    L.on_message(TOPIC_TF, c.encode(M.tf([(T0 + 5 * MS, "map", "odom", Transform()), (T0 + 5 * MS, "odom", "base_link", base)]), TF))
    f = L.take()
    assert f is not None and f.stamp_ns == T0
    assert np.array_equal(f.rgb, rgb)
    assert np.allclose(f.depth, depth.astype(np.float32) * np.float32(0.001))
    want = base @ cam.camera_in_base()
    assert np.allclose(f.camera_pose.as_pose7(), want.as_pose7(), atol=1e-9)
    assert f.odom_pose is not None and f.scan is not None and f.scan.stamp_ns == T0 + 3 * MS
    assert np.allclose(f.scan.sensor_pose.translation, cam.laser_in_base().translation)
    assert L.take() is None  # taken: the same image is never stepped twice

    # two images before the pipeline looks: the older one is dropped, the newer one taken
    for k in (1, 2):
        _feed_frame(L, c, T0 + k * 100 * MS, base, rgb, depth)
    assert L.counters.dropped_frames == 1
    # bad input: counted by reason and topic, nothing raised, nothing kept
    good = c.encode(M.image(T0, cam.OPTICAL_FRAME, rgb, "rgb8", TOPIC_RGB), IMAGE)
    L.on_message(TOPIC_RGB, good[: len(good) // 2])  # truncated
    L.on_message(TOPIC_RGB, b"\x00\x01\x00\x00" + bytes(rng.integers(0, 255, 64, dtype=np.uint8)))  # garbage
    L.on_message(TOPIC_RGB, c.encode(c.twist(1, 1), TWIST))  # another type on the image topic
    L.on_message(TOPIC_RGB, c.encode(M.image(T0 + 60_000 * MS, cam.OPTICAL_FRAME, rgb, "rgb8", TOPIC_RGB), IMAGE))  # future
    L.on_message(TOPIC_RGB, c.encode(M.image(T0 + 50 * MS, cam.OPTICAL_FRAME, rgb, "rgb8", TOPIC_RGB), IMAGE))  # out of order
    bad = L.counters.bad
    assert bad.get("corrupt_cdr /camera/color/image_raw", 0) >= 2
    assert bad.get("future /camera/color/image_raw") == 1
    assert bad.get("out_of_order /camera/color/image_raw") == 1
    assert L.rgb[0] == T0 + 200 * MS
    # the clock going back (a robot restarted without its state): counted, buffers cleared
    L.on_message(TOPIC_CLOCK, c.encode(c.clock(T0 - 10_000 * MS), CLOCK))
    assert bad.get("clock_jump") == 1 and L.rgb is None


def test_commands_are_clamped_and_ramped():
    lim = Limits()
    v, w = clamp(5.0, -9.0, (0.0, 0.0), 10.0, lim)
    assert (v, w) == (lim.v_max, -lim.w_max)
    v, w = clamp(0.5, 1.0, (0.0, 0.0), 0.05, lim)
    assert math.isclose(v, lim.a_max * 0.05) and math.isclose(w, lim.alpha_max * 0.05)
    v, w = clamp(-0.5, 0.0, (0.5, 0.0), 0.05, lim)
    assert math.isclose(v, 0.5 - lim.a_max * 0.05)


def test_world_payload_round_trips():
    from toolkit.live.node import world_from_json
    from toolkit.sim.record import world_payload
    from toolkit.sim.world import load_world

    w = load_world("indoor-controlled")
    got = world_from_json(json.dumps(world_payload(w)))
    assert got.bounds == w.bounds and len(got.objects) == len(w.objects)


@pytest.mark.parametrize("sub", ["robot", "run", "demo", "check"])
def test_every_live_option_is_documented(sub):
    from pathlib import Path

    from toolkit.cli import build_parser

    text = (Path(__file__).resolve().parents[2] / "docs" / "live.md").read_text()
    p = build_parser()
    for name in ("live", sub):
        action = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction")
        p = action.choices[name]
    missing = [o for a in p._actions for o in a.option_strings if o.startswith("--") and o != "--help" and o not in text]
    assert not missing, f"aptk live {sub}: options {missing} appear nowhere in docs/live.md"


def test_series_window_samples_bit_for_bit_as_the_whole_series():
    from toolkit.ingest.sync import sample
    from toolkit.live.frames import Series

    rng = np.random.default_rng(3)
    s = Series(5_000 * MS, 400)
    stamps = np.cumsum(rng.integers(1, 40 * MS, 300)).astype(np.int64) + T0
    q = rng.normal(size=(300, 4))
    poses = np.concatenate([rng.normal(size=(300, 3)), q / np.linalg.norm(q, axis=1, keepdims=True)], axis=1)
    for st, p in zip(stamps, poses):
        assert s.append(int(st), list(p))
    assert not s.append(int(stamps[-1]), list(poses[-1]))  # a repeated stamp is not kept
    kept = len(s)
    assert kept < 300 and s.stamps[-1] - s.stamps[0] <= 5_000 * MS  # the last 5 s only
    all_st, all_ps = np.asarray(s.stamps, np.int64), np.asarray(s.poses, np.float64)
    probes = [all_st[0] - 7 * MS, all_st[0], all_st[-1], all_st[-1] + 30 * MS] + list(rng.integers(all_st[0], all_st[-1], 50))
    for t in probes:
        tt = np.array([t], np.int64)
        w_st, w_ps = s.window(int(t))
        got = sample(np.asarray(w_st, np.int64), np.asarray(w_ps, np.float64), tt)
        want = sample(all_st, all_ps, tt)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1]), t


def test_lookup_path_gives_each_frame_on_the_chain_as_its_own_lookup():
    from toolkit.ingest.sync import TfBuffer, _cross

    rng = np.random.default_rng(4)
    for shape in ((1, 3), (500, 3)):  # the cross product without np.cross: the same bits
        a, b = rng.normal(size=shape), rng.normal(size=shape)
        assert np.array_equal(_cross(a, b), np.cross(a, b))
    rows = [(c, p, 0, Transform.from_xy_yaw(*rng.normal(size=3)).as_pose7(), True) for p, c, _tf in cam.static_tf_chain()]
    for k in range(5):
        rows += [("base_link", "odom", T0 + k * 20 * MS, Transform.from_xy_yaw(k * 0.1, 0.0, k * 0.05).as_pose7(), False),
                 ("odom", "map", T0 + k * 20 * MS, Transform.from_xy_yaw(0.5, -0.2, 0.01 * k).as_pose7(), False)]
    buf = TfBuffer([r[0] for r in rows], [r[1] for r in rows], np.array([r[2] for r in rows], np.int64),
                   np.array([r[3] for r in rows], np.float64), np.array([r[4] for r in rows], bool))
    tt = np.array([T0 + 31 * MS], np.int64)
    path = buf.lookup_path("map", cam.OPTICAL_FRAME, tt)
    assert set(buf.chain(cam.OPTICAL_FRAME, "map")) == set(path)
    for frame, (pose, skew) in path.items():
        want = buf.lookup("map", frame, tt)
        assert np.array_equal(pose, want[0]) and np.array_equal(skew, want[1]), frame


def test_a_frame_is_taken_without_waiting_for_partners_that_cannot_be_nearer():
    c, M = Codec(), Codec().msgs
    L = Latest(c)
    rgb = np.zeros((24, 32, 3), np.uint8)
    depth = np.full((24, 32), 1000, np.uint16)
    base = Transform.from_xy_yaw(1.0, 2.0, 0.5)
    # the newest scan 10 ms before the image, the scanner's period 25 ms: the next one is 15 ms after it at
    # the soonest, so this one is the nearest; the newest odometry 8 ms before: held, not waited for
    L.on_message(TOPIC_SCAN, c.encode(M.scan(LaserScan(T0 - 10 * MS, -1.0, 0.5, 0.1, 30.0, np.ones(5, np.float32)),
                                             cam.LASER_FRAME, 0.025), SCAN))
    L.on_message(TOPIC_ODOM, c.encode(M.odometry(T0 - 8 * MS, base, 0.0, 0.0), ODOMETRY))
    _feed_frame(L, c, T0, base, rgb, depth)
    f = L.take()
    assert f is not None and f.scan is not None and f.scan.stamp_ns == T0 - 10 * MS
    assert f.odom_pose is not None and np.allclose(f.odom_pose.as_pose7(), base.as_pose7())
    # 20 ms after the newest scan: a later one (25 ms after it) would be nearer, so the frame waits for it
    _feed_frame(L, c, T0 + 10 * MS, base, rgb, depth)
    assert L.take() is None
    L.on_message(TOPIC_SCAN, c.encode(M.scan(LaserScan(T0 + 15 * MS, -1.0, 0.5, 0.1, 30.0, np.ones(5, np.float32)),
                                             cam.LASER_FRAME, 0.025), SCAN))
    f = L.take()
    assert f is not None and f.scan.stamp_ns == T0 + 15 * MS


def test_a_new_command_goes_out_at_once_with_its_latency_and_within_the_limits(monkeypatch):
    import toolkit.live.frames as frames

    from toolkit.live.safety import CommandGate

    # the robot clock runs on with the wall clock between /clock messages: frozen here, so that a loaded
    # machine pausing this test cannot make the data stale or the latency long
    monkeypatch.setattr(frames.time, "monotonic", lambda: 1000.0)
    c, M = Codec(), Codec().msgs
    L = Latest(c)
    sent = []
    gate = CommandGate(L, lambda topic, data, msg: sent.append((topic, msg.linear.x, msg.angular.z)), c)
    L.on_message(TOPIC_CLOCK, c.encode(c.clock(T0), CLOCK))
    L.on_message(TOPIC_ODOM, c.encode(M.odometry(T0, Transform(), 0.0, 0.0), ODOMETRY))
    _feed_frame(L, c, T0, Transform(), np.zeros((24, 32, 3), np.uint8), np.zeros((24, 32), np.uint16))
    assert gate.hold_reason() == ""
    lat = gate.set(0.5, 0.0, T0 - 40 * MS)  # the gate thread is not even started: the caller sends it
    assert len(sent) == 1 and sent[0][0] == "/cmd_vel"
    assert lat == pytest.approx(0.04) and list(gate.stats.latencies_s) == [lat]
    assert 0 < sent[0][1] <= Limits().a_max * Limits().period_s + 1e-9  # ramped from standstill
    L.on_message(TOPIC_ESTOP, c.encode(c.boolean(True), BOOL))
    assert gate.set(0.5, 0.0) is None and sent[-1][1:] == (0.0, 0.0)  # the e-stop zeroes it, no ramp
    gate.stop()
    assert gate.set(0.5, 0.0) is None and sent[-1][1:] == (0.0, 0.0)  # stopped: nothing but the final zeros


def test_the_robot_clock_runs_on_from_the_least_delayed_clock_message(monkeypatch):
    """A /clock that reaches the pipeline late (the simulated robot sends the ones due while it rendered a
    frame after that frame) must not set the robot clock back: it runs on from the least delayed of the
    last quarter second; the rate comes from such anchors too, so a late one at either end does not skew it."""
    import toolkit.live.frames as frames

    wall = [100.0]
    monkeypatch.setattr(frames.time, "monotonic", lambda: wall[0])
    c = Codec()

    def run(rate: float, late_ms) -> tuple[Latest, list[float]]:
        L = Latest(c)
        errors = []
        for k in range(int(150 * rate)):  # 50 Hz of robot time, 3 s of wall time
            stamp = T0 + k * 20 * MS
            true_wall = 100.0 + k * 0.020 / rate
            wall[0] = true_wall + late_ms(k) / 1e3  # when it arrives
            L.on_message(TOPIC_CLOCK, c.encode(c.clock(stamp), CLOCK))
            wall[0] += 0.002  # a read of the clock 2 ms later: the true robot clock is then stamp + (late + 2 ms) * rate
            errors.append((L.now_ns() - stamp) / 1e6 - (late_ms(k) + 2.0) * rate)
        return L, errors

    # every third /clock 25 ms late, the others on time (within 0.1 ms)
    L, err = run(1.0, lambda k: 25.0 if k % 3 == 1 else 0.1 * (k % 2))
    assert L.rate == pytest.approx(1.0, abs=1e-3)
    assert max(abs(e) for e in err[50:]) < 0.5  # ms; the newest message's line would be 25 ms behind
    L, err = run(2.0, lambda k: 30.0 if k % 4 == 2 else 0.0)  # twice as fast as the wall clock (--rate 2)
    assert L.rate == pytest.approx(2.0, abs=2e-3)
    assert max(abs(e) for e in err[200:]) < 0.5  # once the rate is known (after a second)
    # this process stalled for 1.3 s: the /clocks sent meanwhile arrive at once, then on time again; the
    # rate between the anchors around the stall is far off and not taken, so the clock stays on the robot's
    L = Latest(c)
    errors = []
    for k in range(400):
        stamp = T0 + k * 20 * MS
        true_wall = 100.0 + k * 0.020
        wall[0] = max(true_wall, 102.3) if 50 <= k <= 115 else true_wall
        L.on_message(TOPIC_CLOCK, c.encode(c.clock(stamp), CLOCK))
        if k > 115:
            errors.append((L.now_ns() - stamp) / 1e6)
    assert L.rate == pytest.approx(1.0, abs=1e-3) and max(abs(e) for e in errors) < 0.5
    # a robot clock that jumps back (restarted without its state): counted, and the clock follows at once
    stamp = T0 - 10_000 * MS
    L.on_message(TOPIC_CLOCK, c.encode(c.clock(stamp), CLOCK))
    assert L.counters.bad.get("clock_jump") == 1 and L.now_ns() == stamp


def test_live_decode_is_the_ingest_decode_with_the_pixels_viewing_the_received_bytes():
    """One decoding path: ``Codec.decode`` is the typestore's CDR deserializer, as the ingest runs it
    (on the bytes as they are), fed a view of the received bytes, so an image's pixels are a numpy
    view of that buffer, not a copy; a truncated or damaged message is still refused."""
    from toolkit.ingest.convert import camera_info_row, image_job, odometry_row, tf_rows

    c, M = Codec(), Codec().msgs
    rng = np.random.default_rng(5)
    rgb = rng.integers(0, 255, (240, 320, 3), dtype=np.uint8)
    depth = rng.integers(0, 9000, (240, 320), dtype=np.uint16)
    base = Transform.from_xy_yaw(1.0, -2.0, 0.3)
    msgs = {"rgb": (M.image(T0, cam.OPTICAL_FRAME, rgb, "rgb8", TOPIC_RGB), IMAGE),
            "depth": (M.image(T0, cam.OPTICAL_FRAME, depth, "16UC1", TOPIC_DEPTH), IMAGE),
            "tf": (M.tf([(T0, "map", "odom", Transform()), (T0, "odom", "base_link", base)]), TF),
            "odom": (M.odometry(T0, base, 0.2, 0.1), ODOMETRY),
            "info": (M.camera_info(T0, cam.OPTICAL_FRAME, cam.default_intrinsics(320, 240)), CAMERA_INFO)}
    for name, (msg, typ) in msgs.items():
        data = c.encode(msg, typ)
        live, ingest = c.decode(data, typ), c.ts.deserialize_cdr(data, typ)
        if typ == IMAGE:
            a, b = image_job(live, name), image_job(ingest, name)
            assert np.array_equal(np.asarray(a.pop("data")), np.asarray(b.pop("data"))) and a == b
            assert np.shares_memory(live.data, np.frombuffer(data, np.uint8))  # zero-copy: the received buffer
        elif typ == TF:
            assert tf_rows(live, False) == tf_rows(ingest, False)
        elif typ == ODOMETRY:
            assert odometry_row(live) == odometry_row(ingest)
        else:
            assert camera_info_row(live) == camera_info_row(ingest)
        for cut in (len(data) // 2, len(data) - 9):  # truncated: refused, as the ingest refuses it
            with pytest.raises(Undecodable) as e:
                c.decode(data[:cut], typ)
            assert e.value.reason == "corrupt_cdr"
            with pytest.raises(Exception):  # noqa: B017 - whatever rosbags raises on a cut payload, it raises
                c.ts.deserialize_cdr(data[:cut], typ)


def test_the_frame_tf_tree_is_the_constructors_tree():
    """``Latest._tf_buffer`` hands ``TfBuffer`` its edges as they are kept; every lookup gives the bits
    the constructor's buffer (the ingest's way, from rows) gives, static edges changing included."""
    c, M = Codec(), Codec().msgs
    L = Latest(c)
    rng = np.random.default_rng(8)
    rgb = np.zeros((24, 32, 3), np.uint8)
    depth = np.full((24, 32), 1000, np.uint16)
    for k in range(6):
        _feed_frame(L, c, T0 + k * 20 * MS, Transform.from_xy_yaw(*rng.normal(size=3)), rgb, depth)
        if k == 3:  # a new static chain: the cached static edges must follow it
            L.on_message(TOPIC_TF_STATIC, c.encode(M.tf([(T0, "base_link", "laser", Transform.from_xy_yaw(0.3, 0.0, 0.1))]), TF))
    for t in (T0 + 7 * MS, T0 + 61 * MS, T0 + 100 * MS, T0 + 130 * MS):
        fast, rows = L._tf_buffer(t), L._tf_buffer_rows(t)
        assert fast.edges.keys() == rows.edges.keys()
        tt = np.array([t], np.int64)
        for frame in (cam.OPTICAL_FRAME, "base_link", "laser"):
            a, b = fast.lookup(fast.root_of(frame), frame, tt), rows.lookup(rows.root_of(frame), frame, tt)
            assert a[0].tobytes() == b[0].tobytes() and a[1].tolist() == b[1].tolist(), (t, frame)
    f = L.take()
    assert f is not None and f.stamp_ns == T0 + 100 * MS


def test_the_allocators_free_pages_are_given_back():
    """``memory.heap_stats`` counts what the C allocator holds; ``release_free`` gives its free pages back:
    after a burst of small allocations is freed, RSS drops and the bytes in use are what they were."""
    from toolkit.live import memory

    if not memory.heap_stats():
        pytest.skip("not glibc: the live node reports no allocator counts there")

    def rss_mb() -> float:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * 4096 / 1e6

    memory.release_free()
    base = memory.heap_stats()
    # ~100 MB in 2-kB chunks: past Python's small-object allocator, under malloc's mmap threshold
    burst = [bytes(2000) + bytes([i % 251]) for i in range(50_000)]
    keep = burst[-1:]
    grown = memory.heap_stats()
    assert grown["heap_in_use_mb"] > base["heap_in_use_mb"] + 50
    del burst
    before = rss_mb()
    freed = memory.heap_stats()
    assert freed["heap_in_use_mb"] < base["heap_in_use_mb"] + 20  # freed ...
    assert memory.release_free() >= 0.0
    assert rss_mb() < before - 30, (before, rss_mb())  # ... and given back to the system
    assert keep


def test_a_damaged_robot_state_file_is_refused_by_name_and_kept(tmp_path):
    from toolkit.live.robot import RobotNode, StateError

    good = {"world": "indoor-controlled", "true": [1.0, 2.0, 0.5], "odom": [1.0, 2.0, 0.5], "clock_ns": 5,
            "wall_time": 0.0, "rate": 1.0, "taken": ["ball_1"]}
    p = tmp_path / "state.json"
    p.write_text(json.dumps(good))
    assert RobotNode._read_state(p) == good
    for text, why in (('{"world": "indoor-controlled", "true": [1', "Expecting"), ("[1, 2]", "not a JSON object"),
                      (json.dumps({**good, "true": "x"}), "'true' must be"),
                      (json.dumps({k: v for k, v in good.items() if k != "clock_ns"}), "missing 'clock_ns'")):
        p.write_text(text)
        with pytest.raises(StateError, match=why) as e:
            RobotNode._read_state(p)
        assert str(p) in str(e.value) and e.value.exit_code == 2
        assert p.read_text() == text  # refused, not overwritten
