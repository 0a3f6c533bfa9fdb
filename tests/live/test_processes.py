"""Two (or three) OS processes on 127.0.0.1 over real Zenoh: the robot (the simulator) and the pipeline.

``--rate`` above 1 keeps them short. The long fault scenarios are marked slow."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time

from pathlib import Path

import pytest

from toolkit.live.transport import free_port

ROOT = Path(__file__).resolve().parents[2]
TASK2 = "pick up the crackers box inside the box"


def log_of(p) -> str:
    return Path(p.log_path).read_text()

INJECT = r"""
import sys, time
import numpy as np
from toolkit.live.codec import Codec
from toolkit.live.transport import ZenohTransport
from toolkit.sim import camera as cam
c = Codec(); M = c.msgs
t = ZenohTransport(connect=[sys.argv[1]])
rng = np.random.default_rng(1)
img = M.image(2_100_000_000_000_000_000, cam.OPTICAL_FRAME, np.zeros((240, 320, 3), np.uint8), "rgb8", "x")
future = c.encode(img, "sensor_msgs/msg/Image")
twist = c.encode(c.twist(0.5, 0.0), "geometry_msgs/msg/Twist")
end = time.monotonic() + float(sys.argv[2])
n = 0
while time.monotonic() < end:
    t.publish("/camera/color/image_raw", b"\x00\x01\x00\x00" + rng.integers(0, 255, 200, dtype=np.uint8).tobytes())
    t.publish("/odometry/filtered", future[:40])        # truncated CDR
    t.publish("/scan", twist)                           # a Twist where a LaserScan belongs
    t.publish("/camera/color/image_raw", future)        # stamped decades ahead
    t.publish("/cmd_vel", b"\x09\x09garbage")           # the robot counts this one
    n += 1
    time.sleep(0.25)
print("injected", n, flush=True)
t.close()
"""


def _aptk(args, timeout):
    return subprocess.run([sys.executable, "-m", "toolkit", *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)


def _live_task2(procs, tmp_path, *, inject: bool, extra: list[str] = ()) -> tuple[dict, str]:
    """The indoor world's second task, live in AP mode, recorded; returns the run's JSON and its output."""
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    robot = procs.robot(port, rate=2.0, camera_hz=5.0)
    inj = procs.python(INJECT, "inject", ep, "30") if inject else None
    rec, js = tmp_path / "run.mcap", tmp_path / "run.json"
    run = procs.aptk(["live", "run", "--connect", ep, "--connect-timeout", "90", "--mode", "ap", "--instruction", TASK2, "--max-tasks", "1",
                      "--record", str(rec), "--json", str(js), "--timeout", "150", *extra], "pipeline")
    rc = run.wait(200)
    out = log_of(run)
    assert rc == 0, out
    if inj is not None:
        inj.kill()
    robot.send_signal(signal.SIGINT)
    assert robot.wait(30) == 130, log_of(robot)
    e = json.loads(js.read_text())
    assert e["tasks"] and e["tasks"][0]["success"] is True, out + json.dumps(e["events"])
    assert e["grasped"] == ["crackers_1"], out  # the robot's arm grasped the task's true target
    assert e["counts"]["cycles"] >= 3 and e["counts"]["latency_p50_s"] is not None
    ct = e["counts"]["cycle_timing"]  # where the latency went: the frame's age, the step, the rest
    assert ct["cycles"] == e["counts"]["cycles"] and 0 < ct["age_s_p50"] < ct["latency_s_p50"], ct
    assert ct["step_s_p50"] <= ct["in_node_s_p50"], ct
    assert 0 < e["counts"]["keyframes"] <= e["counts"]["keyframe_capacity"] == 200
    assert e["config"]["pose_window"] == e["counts"]["pose_window"] == 120  # a live run bounds its pose graphs
    assert 0 < e["counts"]["pose_nodes"] <= 120 + 10 + 1  # (a layer may wait a frame per other layer)
    assert 0 < e["counts"]["keyframe_bytes"] <= e["counts"]["keyframes"] * 320 * 240 * 5 * 1.01  # PNG pairs, at most raw
    from toolkit.live.memory import heap_stats

    if heap_stats():  # glibc: the allocator's counts ride along (a leak shows in them, not only in RSS)
        assert e["counts"]["heap_in_use_mb"] > 50 and e["counts"]["heap_free_mb"] >= 0, e["counts"]
    assert rec.is_file() and not list(tmp_path.glob(".run.mcap*")), "no recording, or a temporary one left behind"
    return e, log_of(robot)


def test_second_task_completes_live_in_ap_with_a_corrupting_third_publisher(procs, tmp_path):
    e, robot_out = _live_task2(procs, tmp_path, inject=True)
    bad = e["counts"]["bad_messages"]
    assert any(k.startswith("corrupt_cdr /camera/color/image_raw") for k in bad), bad
    assert any(k.startswith("corrupt_cdr /odometry/filtered") for k in bad), bad
    assert any(k.startswith("future /camera/color/image_raw") for k in bad), bad
    assert "bad_header" in robot_out, robot_out  # the robot counted the garbage /cmd_vel and went on


@pytest.mark.slow
def test_the_recording_ingests_and_steps_again_to_the_same_run(procs, tmp_path):
    _live_task2(procs, tmp_path, inject=False, extra=["--rerun", str(tmp_path / "run.rrd")])
    assert (tmp_path / "run.rrd").stat().st_size > 10_000  # the Rerun recording of the run
    rec = tmp_path / "run.mcap"
    r = _aptk(["ingest", str(rec), "--out", str(tmp_path / "ds"), "--quiet"], 120)
    assert r.returncode == 0, r.stderr
    r = _aptk(["live", "check", str(rec), "--quiet"], 180)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "same detections, map and decisions as the live run" in r.stdout, r.stdout
    r = _aptk(["replay", str(tmp_path / "ds"), "--mode", "ap", "--quiet", "--limit", "40"], 180)
    assert r.returncode == 0, r.stderr
    assert "AP:" in r.stdout


def test_connect_to_an_address_with_no_robot_gives_up_within_its_timeout_with_one_line():
    import socket

    with socket.socket() as silent:  # accepts TCP and never answers: no Zenoh router behind it
        silent.bind(("127.0.0.1", 0))
        silent.listen(4)
        port = silent.getsockname()[1]
        # the same start-up, refused before connecting: what the machine takes to get that far
        t0 = time.monotonic()
        r = _aptk(["live", "run", "--connect", "tcp/127.0.0.1:7447", "--connect-timeout", "0"], 60)
        start_up = time.monotonic() - t0
        assert r.returncode == 2 and r.stderr.startswith("aptk: error: --connect-timeout 0"), r.stderr
        t0 = time.monotonic()
        r = _aptk(["live", "run", "--connect", f"tcp/127.0.0.1:{port}", "--connect-timeout", "2", "--instruction", "go to the chair"], 60)
        took = time.monotonic() - t0
    assert r.returncode == 2, r.stdout + r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"aptk: error: no Zenoh router answered at tcp/127.0.0.1:{port} within 2 s"), r.stderr
    assert "Traceback" not in r.stderr
    # 2 s of waiting beside the start-up (a slow machine's included), not Zenoh's or TCP's own timeouts (60 s)
    assert took < 2 * start_up + 12, (took, start_up)


COMMANDER = r"""
import sys, time
from toolkit.live.codec import Codec
from toolkit.live.transport import ZenohTransport
c = Codec()
t = ZenohTransport(connect=[sys.argv[1]])
msg = c.encode(c.twist(0.0, 0.5), "geometry_msgs/msg/Twist")
print("commanding", flush=True)
while True:
    t.publish("/cmd_vel", msg)
    time.sleep(0.05)
"""


def test_deadman_stops_the_base_when_its_commander_is_killed_and_the_estop_latches(procs, observer_factory):
    from toolkit.live.codec import Codec

    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    procs.robot(port, rate=1.0, camera_hz=1.0)
    obs = observer_factory(port)
    cmd = procs.python(COMMANDER, "commander", ep)
    obs.wait_for(lambda o: o.odom and o.odom[-1][2] > 0.45, 40, "the base turning at 0.5 rad/s")
    cmd.kill()  # SIGKILL: no last word, only the deadman can stop the base
    cmd.wait(10)
    t_kill = time.monotonic()
    obs.wait_for(lambda o: o.odom and o.odom[-1][2] == 0.0, 10, "the deadman stop")
    assert time.monotonic() - t_kill < 3.0  # deadman 0.5 s + delivery on a loaded machine
    n = len(obs.odom)
    time.sleep(0.5)
    assert all(w == 0.0 for _s, _v, w in obs.odom[n:])

    # e-stop: latched until released, whatever /cmd_vel says
    c = Codec()
    cmd = procs.python(COMMANDER, "commander2", ep)
    obs.wait_for(lambda o: o.odom and o.odom[-1][2] > 0.45, 20, "turning again")
    obs.t.publish("/e_stop", c.encode(c.boolean(True), "std_msgs/msg/Bool"))
    obs.wait_for(lambda o: o.odom and o.odom[-1][2] == 0.0, 15, "the e-stop")
    time.sleep(1.0)
    assert obs.odom[-1][2] == 0.0  # still stopped: the commander keeps sending
    obs.t.publish("/e_stop", c.encode(c.boolean(False), "std_msgs/msg/Bool"))
    obs.wait_for(lambda o: o.odom and o.odom[-1][2] > 0.45, 15, "moving after the release")
    cmd.kill()


@pytest.mark.slow
def test_stale_odometry_stops_the_robot_and_sigint_closes_the_recording(procs, observer_factory, tmp_path):
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    # odometry (and its /tf) stops for 3 simulated seconds, 4 s after the pipeline began commanding
    procs.robot(port, rate=2.0, camera_hz=5.0, extra=["--fault", "odometry:4:3"])
    obs = observer_factory(port)
    rec = tmp_path / "run.mcap"
    run = procs.aptk(["live", "run", "--connect", ep, "--connect-timeout", "90", "--instruction", TASK2, "--record", str(rec)], "pipeline")
    # the hold's start: when the first status that says so arrived (not when this thread noticed it: a
    # short hold may have sent its last such status by then)
    t_held, first_held = obs.wait_for(lambda o: [(t, s) for t, s in o.status if s.get("held") == "stale odometry"], 120,
                                      "a stale-odometry hold")[0]
    # the hold's end: the first status after it that holds for no reason; the window to check ends at the
    # last status before that which still said "stale odometry" (the gate's reason when it was written)
    released = obs.wait_for(lambda o: [t for t, s in o.status if t > t_held and s.get("held") == ""], 60, "the hold's end")
    with obs.lock:
        t_last = max(t for t, s in obs.status if t_held <= t < released[0] and s.get("held") == "stale odometry")
        # while held, every command is zero (the first ramp down from the last one: skip 0.2 s)
        late = [(v, w) for t, v, w in obs.cmds if t_held + 0.2 < t < t_last]
    if t_last > t_held + 0.4:  # a window long enough to hold commands (a loaded machine can delay statuses)
        assert late and all(v == 0.0 and w == 0.0 for v, w in late), late[:10]
    obs.wait_for(lambda o: [s for _t, s in o.status if (s.get("task_result") or {}).get("success")], 150, "the task done")
    assert first_held["state"] in ("stale odometry", "running")
    run.send_signal(signal.SIGINT)
    assert run.wait(60) == 130, log_of(run)
    assert rec.is_file() and not list(tmp_path.glob(".run.mcap*"))
    r = _aptk(["ingest", str(rec), "--out", str(tmp_path / "ds"), "--quiet"], 120)
    assert r.returncode == 0, r.stderr


@pytest.mark.slow
def test_robot_killed_and_restarted_mid_task_the_pipeline_keeps_its_map_and_finishes(procs, observer_factory, tmp_path):
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    state = tmp_path / "robot-state.json"
    robot = procs.robot(port, rate=2.0, camera_hz=5.0, extra=["--state", str(state)])
    obs = observer_factory(port)
    run = procs.aptk(["live", "run", "--connect", ep, "--connect-timeout", "90", "--instruction", TASK2, "--max-tasks", "1",
                      "--json", str(tmp_path / "run.json"), "--timeout", "240"], "pipeline")
    obs.wait_for(lambda o: [s for _t, s in o.status if s.get("cycles", 0) >= 3], 150, "three cycles")
    robot.kill()
    robot.wait(10)
    time.sleep(2.0)
    robot = procs.robot(port, rate=2.0, camera_hz=5.0, extra=["--state", str(state)], name="robot2")
    assert run.wait(240) == 0, log_of(run)
    e = json.loads((tmp_path / "run.json").read_text())
    assert e["tasks"][0]["success"] is True, log_of(run)
    assert any(ev in ("disconnected", "stale odometry", "stale camera") for ev in e["events"]), e["events"]
    assert e["grasped"] == ["crackers_1"]


@pytest.mark.slow
def test_the_pipeline_killed_mid_motion_the_robot_stops_by_its_deadman(procs, observer_factory):
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    robot = procs.robot(port, rate=1.0, camera_hz=5.0)
    obs = observer_factory(port)
    run = procs.aptk(["live", "run", "--connect", ep, "--connect-timeout", "90", "--instruction", TASK2], "pipeline")
    # kill while the newest command is a moving one and the base follows it
    obs.wait_for(lambda o: o.cmds and (abs(o.cmds[-1][1]) > 0.1 or abs(o.cmds[-1][2]) > 0.1) and o.odom
                 and (abs(o.odom[-1][1]) > 0.05 or abs(o.odom[-1][2]) > 0.05), 150, "the robot moving")
    run.kill()  # SIGKILL: the pipeline cannot send a last zero
    run.wait(10)
    t_kill = time.monotonic()
    obs.wait_for(lambda o: o.odom and o.odom[-1][1] == 0.0 and o.odom[-1][2] == 0.0, 10, "the deadman stop")
    assert time.monotonic() - t_kill < 3.0  # deadman 0.5 s + delivery on a loaded machine
    n = len(obs.odom)
    time.sleep(1.0)
    assert all(v == 0.0 and w == 0.0 for _s, v, w in obs.odom[n:])
    robot.send_signal(signal.SIGINT)
    assert robot.wait(30) == 130
    assert re.search(r"(?<!\d)[1-9]\d* deadman stops", log_of(robot)), log_of(robot)  # the deadman stopped it
