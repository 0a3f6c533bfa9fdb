"""Record a simulated Husky run as a real log: ROS 1 bag, ROS 2 bag (MCAP storage) or plain MCAP.

The run is event-driven on one simulated clock: odometry ticks (50 Hz, where the route follower
also updates its command), lidar ticks (40 Hz) and camera ticks (15 Hz) each have a nominal period
plus small seeded header-stamp jitter; the simulator is integrated exactly up to each event, so
a camera frame is rendered at its own header stamp. Every message gets a log time = header stamp
+ a small seeded transport latency, and messages are written in log-time order. Nothing reads the
wall clock, so the same world, route and seed give byte-identical files.

Topics (see docs/simulator.md): /camera/color/image_raw (or .../compressed), /camera/color/camera_info,
/camera/aligned_depth_to_color/image_raw, /odometry/filtered, /tf, /tf_static, /scan, /instruction,
/sim/ground_truth, /sim/world.
"""

from __future__ import annotations

import heapq
import json
import math
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..progress import progress_bar
from ..transforms import wrap_angle
from ..yamlpos import safe_load
from . import camera as cam
from .messages_ros import CAMERA_INFO, COMPRESSED, IMAGE, ODOMETRY, SCAN, STRING, TF
from .simulator import Simulator
from .sinks import open_sink
from .world import Instruction, WorldSpec

DEFAULT_START_NS = 1_600_000_000_000_000_000  # 2020-09-13T12:26:40Z: a fixed epoch, never the wall clock
TOPIC_RGB = "/camera/color/image_raw"
TOPIC_RGB_COMPRESSED = "/camera/color/image_raw/compressed"
TOPIC_DEPTH = "/camera/aligned_depth_to_color/image_raw"
TOPIC_INFO = "/camera/color/camera_info"
TOPIC_ODOM = "/odometry/filtered"
TOPIC_TF = "/tf"
TOPIC_TF_STATIC = "/tf_static"
TOPIC_SCAN = "/scan"
TOPIC_INSTRUCTION = "/instruction"
TOPIC_GT = "/sim/ground_truth"
TOPIC_WORLD = "/sim/world"

WAYPOINT_TOLERANCE = 0.08  # metres
FLUSH_LAG_NS = 200_000_000  # messages older than this behind the clock can no longer be overtaken
STUCK_NS = 3_000_000_000  # blocked by a collision this long: the route is given up


@dataclass(frozen=True)
class RouteSpec:
    """Either waypoints (x, y) in the map frame, or a scripted teleop: (v m/s, w rad/s, seconds) segments."""

    waypoints: tuple[tuple[float, float], ...] = ()
    teleop: tuple[tuple[float, float, float], ...] = ()

    def __post_init__(self) -> None:
        if self.waypoints and self.teleop:
            raise ConfigError("a route is either waypoints or teleop segments, not both")


def parse_route(text: str) -> RouteSpec:
    """``"x,y;x,y;..."`` waypoints, ``"teleop:v,w,s;v,w,s"`` segments, or a YAML file with
    ``waypoints: [[x, y], ...]`` or ``teleop: [[v, w, s], ...]``."""
    s = text.strip()
    p = Path(s)
    if p.suffix in (".yaml", ".yml", ".json") or (p.is_file() and ";" not in s):
        if not p.is_file():
            raise ConfigError(f"route file not found: {s}")
        d = safe_load(p.read_text(encoding="utf-8"))
        if not isinstance(d, dict) or not ({"waypoints", "teleop"} & set(d)):
            raise ConfigError(f"{s}: a route file is a mapping with 'waypoints: [[x, y], ...]' or 'teleop: [[v, w, seconds], ...]'")
        try:
            if "waypoints" in d:
                return RouteSpec(waypoints=tuple((float(a), float(b)) for a, b in d["waypoints"]))
            return RouteSpec(teleop=tuple((float(a), float(b), float(c)) for a, b, c in d["teleop"]))
        except (TypeError, ValueError):
            raise ConfigError(f"{s}: waypoints are [x, y] pairs, teleop segments [v, w, seconds] triples") from None
    teleop = s.startswith("teleop:")
    body = s[len("teleop:"):] if teleop else s
    n = 3 if teleop else 2
    items = []
    for i, part in enumerate(x for x in body.split(";") if x.strip()):
        try:
            vals = tuple(float(v) for v in part.split(","))
        except ValueError:
            vals = ()
        if len(vals) != n:
            what = "v,w,seconds" if teleop else "x,y"
            raise ConfigError(f"--route item {i + 1} {part!r}: expected {what} numbers separated by commas, items by ';'")
        items.append(vals)
    if not items:
        raise ConfigError("--route is empty; give 'x,y;x,y' waypoints or 'teleop:v,w,s;...'")
    return RouteSpec(teleop=tuple(items)) if teleop else RouteSpec(waypoints=tuple(items))


def parse_instruction(text: str) -> Instruction:
    """``"t=2.0:retrieve the ball inside the box"`` (seconds from the start)."""
    s = text.strip()
    if s.startswith("t="):
        head, sep, body = s[2:].partition(":")
        try:
            t = float(head)
        except ValueError:
            t = -1.0
        if sep and t >= 0 and body.strip():
            return Instruction(t, body.strip())
    raise ConfigError(f"--instruction {text!r}: expected 't=SECONDS:text', e.g. 't=2.0:retrieve the ball inside the box'")


@dataclass
class RecordSummary:
    path: str
    format: str
    world: str
    seed: int
    duration_s: float
    frames: int
    messages: dict[str, int]
    bytes: int
    wall_s: float
    distance_m: float
    route_completed: bool
    collided: bool  # some motion was stopped by a collision
    final_pose: list[float] = field(default_factory=list)  # x, y, yaw (truth)

    def to_dict(self) -> dict:
        return asdict(self)

    def render_text(self) -> str:
        lines = [
            f"wrote {self.path} ({self.format}, {self.bytes / 1e6:.1f} MB): world {self.world}, seed {self.seed}",
            f"  {self.duration_s:.1f} s simulated, {self.frames} camera frames, {self.distance_m:.1f} m driven, "
            f"route {'completed' if self.route_completed else 'NOT completed'}{', stopped by a collision' if self.collided else ''}",
            f"  {self.wall_s:.1f} s wall time, {self.frames / self.wall_s if self.wall_s else 0:.1f} frames/s",
        ]
        for topic in sorted(self.messages):
            lines.append(f"  {topic:45s} {self.messages[topic]:6d}")
        return "\n".join(lines)


class RouteFollower:
    """Turn toward the next waypoint, then drive with proportional heading correction."""

    def __init__(self, route: RouteSpec, speed: float, turn_rate: float = 1.0) -> None:
        self.route = route
        self.speed = speed
        self.turn_rate = turn_rate
        self.i = 0
        self.elapsed = 0.0
        self.done = not (route.waypoints or route.teleop)
        self.stuck = False

    def command(self, x: float, y: float, yaw: float, dt: float) -> tuple[float, float]:
        if self.done:
            return 0.0, 0.0
        if self.route.teleop:
            t = self.elapsed
            self.elapsed += dt
            for v, w, s in self.route.teleop:
                if t < s:
                    return v, w
                t -= s
            self.done = True
            return 0.0, 0.0
        while self.i < len(self.route.waypoints):
            gx, gy = self.route.waypoints[self.i]
            d = math.hypot(gx - x, gy - y)
            if d > WAYPOINT_TOLERANCE:
                break
            self.i += 1
        else:
            self.done = True
            return 0.0, 0.0
        err = wrap_angle(math.atan2(gy - y, gx - x) - yaw)
        w = float(np.clip(2.5 * err, -self.turn_rate, self.turn_rate))
        if abs(err) > 0.35:
            return 0.0, w
        v = min(self.speed, 0.8 * d + 0.05) * math.cos(err)
        return v, w


def record_run(world: WorldSpec, out_path: str | Path, *, route: RouteSpec | None = None,
               instructions: list[Instruction] | list[tuple[float, str]] | None = None, fmt: str = "ros1", seed: int = 0,
               width: int = 320, height: int = 240, compressed: bool = False, camera_hz: float = 15.0,
               odom_hz: float = 50.0, lidar_hz: float = 40.0, speed: float = 0.5, duration_s: float | None = None,
               max_frames: int | None = None, noise: bool = True, lighting: float = 1.0, jpeg_quality: int = 90,
               compression: str = "none", start_ns: int = DEFAULT_START_NS, quiet: bool = False) -> RecordSummary:
    """Drive ``world``'s robot along ``route`` (default: the world's route) and write a recording."""
    for name, hz in (("camera", camera_hz), ("odometry", odom_hz), ("lidar", lidar_hz)):
        if not 0 < hz <= 1000:
            raise ConfigError(f"{name} rate must be in (0, 1000] Hz, got {hz}")
    if not (16 <= width <= cam.MAX_SIZE[0] and 12 <= height <= cam.MAX_SIZE[1]):
        raise ConfigError(f"image size {width}x{height}: width and height go up to {cam.MAX_SIZE[0]}x{cam.MAX_SIZE[1]}")
    if not 0 < speed <= 1.0:
        raise ConfigError(f"speed {speed} m/s: the Husky drives at most 1.0 m/s")
    route = route if route is not None else RouteSpec(waypoints=tuple(world.route))
    instr = [i if isinstance(i, Instruction) else Instruction(float(i[0]), str(i[1])) for i in (instructions if instructions is not None else world.instructions)]
    instr.sort(key=lambda i: i.t_s)

    ss = np.random.SeedSequence([int(seed), 7])
    rng_sim, rng_time = (np.random.default_rng(s) for s in ss.spawn(2))
    sim = Simulator(world, seed=int(rng_sim.integers(2**63)), width=width, height=height, noise=noise, start_ns=start_ns, lighting=lighting)
    follower = RouteFollower(route, speed)
    t0_wall = time.perf_counter()

    sink = open_sink(fmt, out_path, compression)
    M = sink.msgs
    renders = ThreadPoolExecutor(max_workers=1, thread_name_prefix="aptk-render")
    # placeholders with the images' shapes and dtypes: the messages' fields are set from them, the data later
    rgb_shape = np.zeros((height, width, 3), np.uint8)
    depth_shape = np.zeros((height, width), np.uint16)
    try:
        rgb_topic = TOPIC_RGB_COMPRESSED if compressed else TOPIC_RGB
        h_world = sink.add(TOPIC_WORLD, STRING, latched=True)
        h_static = sink.add(TOPIC_TF_STATIC, TF, latched=True)
        h_tf = sink.add(TOPIC_TF, TF)
        h_odom = sink.add(TOPIC_ODOM, ODOMETRY)
        h_scan = sink.add(TOPIC_SCAN, SCAN)
        h_info = sink.add(TOPIC_INFO, CAMERA_INFO)
        h_rgb = sink.add(rgb_topic, COMPRESSED if compressed else IMAGE)
        h_depth = sink.add(TOPIC_DEPTH, IMAGE)
        h_gt = sink.add(TOPIC_GT, STRING)
        h_instr = sink.add(TOPIC_INSTRUCTION, STRING)

        queue: list = []
        counter = 0

        def emit(handle, log_ns: int, msg) -> None:
            nonlocal counter
            heapq.heappush(queue, (int(log_ns), counter, handle, msg))
            counter += 1

        def flush(before_ns: int | None) -> None:
            while queue and (before_ns is None or queue[0][0] < before_ns):
                log_ns, _, handle, msg = heapq.heappop(queue)
                sink.write(handle, log_ns, msg.resolve() if isinstance(msg, _Pending) else msg)

        emit(h_world, start_ns, M.string(json.dumps(world_payload(world), separators=(",", ":"))))
        emit(h_static, start_ns, M.tf([(start_ns, p, c, t) for p, c, t in cam.static_tf_chain()]))

        periods = {"odom": 1e9 / odom_hz, "lidar": 1e9 / lidar_hz, "camera": 1e9 / camera_hz}
        jitter = {"odom": 0.2e6, "lidar": 0.3e6, "camera": 0.8e6}  # header stamp jitter sigma, ns
        index = {"odom": 0, "lidar": 0, "camera": 0}

        def next_stamp(kind: str) -> int:
            k = index[kind]
            j = float(np.clip(rng_time.normal(0.0, jitter[kind]), -3 * jitter[kind], 3 * jitter[kind])) if noise else 0.0
            return start_ns + int(round(k * periods[kind] + (j if k else 0.0)))

        pending = {kind: next_stamp(kind) for kind in periods}
        instr_i = 0
        last_instr_ns = start_ns + int(round(instr[-1].t_s * 1e9)) if instr else start_ns
        stop_ns = None if duration_s is None else start_ns + int(round(duration_s * 1e9))
        route_done_ns: int | None = None
        last_tf_ns = -1
        collided, stuck_at = False, None
        frames = 0
        v_cmd, w_cmd = 0.0, 0.0
        scan_time = 1.0 / lidar_hz
        est_total = int((duration_s or 60.0) * camera_hz)

        with progress_bar("recording", total=max_frames or est_total, quiet=quiet, unit="frames") as advance:
            while True:
                kind = min(pending, key=lambda k: (pending[k], k))
                t_ns = pending[kind]
                # idle instructions due before this event
                while instr_i < len(instr) and start_ns + int(round(instr[instr_i].t_s * 1e9)) <= t_ns:
                    it_ns = start_ns + int(round(instr[instr_i].t_s * 1e9))
                    emit(h_instr, it_ns, M.string(instr[instr_i].text))
                    instr_i += 1
                end_ns = stop_ns
                if end_ns is None and route_done_ns is not None:
                    end_ns = max(route_done_ns + 1_000_000_000, last_instr_ns + 2_000_000_000)
                if (end_ns is not None and t_ns > end_ns) or (max_frames is not None and frames >= max_frames):
                    break
                if t_ns > sim.clock_ns:
                    sim.advance(v_cmd, w_cmd, (t_ns - sim.clock_ns) / 1e9)
                    sim.clock_ns = t_ns  # exact integer clock despite float seconds
                    x, y, _ = sim._true
                    if sim.collided:
                        collided = True
                        if stuck_at is None:
                            stuck_at = (t_ns, x, y)
                    if stuck_at is not None:
                        if math.hypot(x - stuck_at[1], y - stuck_at[2]) > 0.1:
                            stuck_at = None  # it got free
                        elif t_ns - stuck_at[0] > STUCK_NS and not follower.done:
                            follower.done, follower.stuck = True, True  # give up the route; the run ends as usual
                if kind == "odom":
                    x, y, yaw = sim._true
                    v_cmd, w_cmd = follower.command(x, y, yaw, periods["odom"] / 1e9)
                    if follower.done and route_done_ns is None:
                        route_done_ns = t_ns
                    v, w = sim.velocity
                    emit(h_odom, t_ns + 1_000_000, M.odometry(t_ns, sim.odom_pose, v, w))
                    if t_ns != last_tf_ns:
                        emit(h_tf, t_ns + 1_000_000, _tf_msg(M, sim, t_ns))
                        last_tf_ns = t_ns
                elif kind == "lidar":
                    s = sim.scan()
                    emit(h_scan, t_ns + 2_000_000, M.scan(s, cam.LASER_FRAME, scan_time))
                else:
                    # The render (and what is derived from its pixels: JPEG, depth in mm, ground truth)
                    # runs in one worker thread, in frame order, so it uses the renderer's generator
                    # exactly as a sequential loop would; the main thread meanwhile steps odometry and
                    # lidar. Messages are built here, in the same order as ever (header seq numbers),
                    # and get their pixel data when they are written, at most FLUSH_LAG_NS later.
                    job = renders.submit(_camera_payload, sim, t_ns, sim.true_camera_pose, sim.true_pose, compressed, jpeg_quality)
                    lat = t_ns + 10_000_000 + int(rng_time.integers(0, 3_000_000))
                    if t_ns != last_tf_ns:  # one /tf per stamp: a camera tick may coincide with an odometry tick
                        emit(h_tf, t_ns + 1_000_000, _tf_msg(M, sim, t_ns))
                        last_tf_ns = t_ns
                    emit(h_info, lat, M.camera_info(t_ns, cam.OPTICAL_FRAME, sim.intrinsics))
                    if compressed:
                        rgb_msg = M.compressed(t_ns, cam.OPTICAL_FRAME, b"", rgb_topic)
                    else:
                        rgb_msg = M.image(t_ns, cam.OPTICAL_FRAME, rgb_shape, "rgb8", rgb_topic)
                    depth_msg = M.image(t_ns, cam.OPTICAL_FRAME, depth_shape, "16UC1", TOPIC_DEPTH)
                    gt_msg = M.string("")
                    emit(h_rgb, lat, _Pending(job, rgb_msg, 0))
                    emit(h_depth, lat + 500_000, _Pending(job, depth_msg, 1))
                    emit(h_gt, lat, _Pending(job, gt_msg, 2))
                    frames += 1
                    advance(1)
                index[kind] += 1
                pending[kind] = next_stamp(kind)
                flush(t_ns - FLUSH_LAG_NS)
            flush(None)  # instructions due after the end are not part of this (shorter) run
        renders.shutdown()
        sink.close()
    except BaseException:
        renders.shutdown(cancel_futures=True)
        sink.abort()
        raise
    out = Path(out_path)
    size = sum(p.stat().st_size for p in out.rglob("*") if p.is_file()) if out.is_dir() else out.stat().st_size
    x, y, yaw = sim._true
    return RecordSummary(
        path=str(out_path), format=fmt, world=world.name, seed=int(seed), duration_s=(sim.clock_ns - start_ns) / 1e9,
        frames=frames, messages=dict(sorted(sink.counts.items())), bytes=int(size), wall_s=time.perf_counter() - t0_wall,
        distance_m=round(sim.distance_m, 3), route_completed=follower.done and not follower.stuck, collided=collided,
        final_pose=[x, y, yaw],
    )


def _tf_msg(M, sim: Simulator, t_ns: int):
    return M.tf([(t_ns, "map", "odom", sim.map_to_odom), (t_ns, "odom", cam.BASE_FRAME, sim.odom_pose)])


class _Pending:
    """A message whose pixel data is still being rendered: ``resolve`` waits for the frame and fills
    field ``data`` with part ``part`` of the worker's result (0 RGB, 1 depth, 2 ground-truth JSON)."""

    __slots__ = ("job", "msg", "part")

    def __init__(self, job: Future, msg, part: int) -> None:
        self.job, self.msg, self.part = job, msg, part

    def resolve(self):
        self.msg.data = self.job.result()[self.part]
        return self.msg


def _camera_payload(sim: Simulator, t_ns: int, camera_pose, robot_pose, compressed: bool, jpeg_quality: int):
    """Render one camera frame and derive the three payloads (runs in the render thread)."""
    from .simulator import ground_truth_dict

    res = sim.renderer.render(camera_pose, lighting=sim.lighting)
    if compressed:
        rgb = np.frombuffer(encode_jpeg(res.rgb, jpeg_quality), np.uint8)
    else:
        rgb = res.rgb.reshape(-1)
    depth_mm = np.clip(np.rint(res.depth * 1000.0), 0, 65535).astype(np.uint16)
    gt = ground_truth_dict(sim.world, t_ns, robot_pose, camera_pose, res)
    return rgb, depth_mm.reshape(-1).view(np.uint8), json.dumps(gt, separators=(",", ":"))


def world_payload(world: WorldSpec) -> dict:
    """The /sim/world payload: the world file as a mapping, the placed objects and the relations."""
    objects = [
        {"id": o.id, "class": o.class_name, "position": list(o.position), "yaw": o.yaw, "size": list(o.size),
         "variant": o.variant, "parent": o.parent, "parent_relation": o.parent_relation}
        for o in world.objects
    ]
    return {"spec": world.to_dict(), "objects": objects, "relations": [list(r) for r in world.relations()]}


def encode_jpeg(rgb: np.ndarray, quality: int = 90) -> bytes:
    import cv2

    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return buf.tobytes()
