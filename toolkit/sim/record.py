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

from ..atomic import check_output_path, recover
from ..errors import ConfigError, OutputError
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
MAX_DURATION_S = 24 * 3600.0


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
               compression: str = "none", start_ns: int = DEFAULT_START_NS, quiet: bool = False,
               force: bool = False) -> RecordSummary:
    """Drive ``world``'s robot along ``route`` (default: the world's route) and write a recording.

    An existing ``out_path`` is replaced only with ``force``, and only when it is a recording (a file,
    or a ROS 2 bag folder with metadata.yaml), once the new one is complete."""
    _check_settings(camera_hz, odom_hz, lidar_hz, width, height, speed, duration_s, max_frames, lighting, jpeg_quality)
    out = check_record_output(out_path, fmt, force)
    route = route if route is not None else RouteSpec(waypoints=tuple(world.route))
    given = instructions if instructions is not None else world.instructions
    instr = [i if isinstance(i, Instruction) else Instruction(float(i[0]), str(i[1])) for i in given]
    instr.sort(key=lambda i: i.t_s)

    ss = np.random.SeedSequence([int(seed), 7])
    rng_sim, rng_time = (np.random.default_rng(s) for s in ss.spawn(2))
    sim = Simulator(world, seed=int(rng_sim.integers(2**63)), width=width, height=height, noise=noise, start_ns=start_ns, lighting=lighting)
    follower = RouteFollower(route, speed)
    t0_wall = time.perf_counter()

    sink = open_sink(fmt, out, compression)
    renders = ThreadPoolExecutor(max_workers=1, thread_name_prefix="aptk-render")
    try:
        rec = _Recording(sim, follower, sink, rng_time, instr, start_ns, compressed, jpeg_quality, noise, renders,
                         rates=(odom_hz, lidar_hz, camera_hz), duration_s=duration_s, size=(width, height))
        rec.emit(rec.h.world, start_ns, sink.msgs.string(json.dumps(world_payload(world), separators=(",", ":"))))
        rec.emit(rec.h.static, start_ns, sink.msgs.tf([(start_ns, p, c, t) for p, c, t in cam.static_tf_chain()]))
        est_total = int((duration_s or 60.0) * camera_hz)
        with progress_bar("recording", total=max_frames or est_total, quiet=quiet, unit="frames") as advance:
            rec.run(max_frames, advance)
        renders.shutdown()
        sink.close()
    except BaseException:
        renders.shutdown(cancel_futures=True)
        sink.abort()
        raise
    size = sum(p.stat().st_size for p in out.rglob("*") if p.is_file()) if out.is_dir() else out.stat().st_size
    x, y, yaw = sim._true
    return RecordSummary(
        path=str(out_path), format=fmt, world=world.name, seed=int(seed), duration_s=(sim.clock_ns - start_ns) / 1e9,
        frames=rec.frames, messages=dict(sorted(sink.counts.items())), bytes=int(size), wall_s=time.perf_counter() - t0_wall,
        distance_m=round(sim.distance_m, 3), route_completed=follower.done and not follower.stuck, collided=rec.collided,
        final_pose=[x, y, yaw],
    )


def _check_settings(camera_hz, odom_hz, lidar_hz, width, height, speed, duration_s, max_frames, lighting, jpeg_quality) -> None:
    for name, hz in (("camera", camera_hz), ("odometry", odom_hz), ("lidar", lidar_hz)):
        if not 0 < hz <= 1000:
            raise ConfigError(f"{name} rate must be in (0, 1000] Hz, got {hz}")
    if not (16 <= width <= cam.MAX_SIZE[0] and 12 <= height <= cam.MAX_SIZE[1]):
        raise ConfigError(f"image size {width}x{height}: width and height go up to {cam.MAX_SIZE[0]}x{cam.MAX_SIZE[1]}")
    if not 0 < speed <= 1.0:
        raise ConfigError(f"speed {speed} m/s: the Husky drives at most 1.0 m/s")
    if duration_s is not None and not (0 < duration_s <= MAX_DURATION_S):
        raise ConfigError(f"--duration {duration_s}: give simulated seconds in (0, {MAX_DURATION_S:g}]")
    if max_frames is not None and max_frames < 1:
        raise ConfigError(f"--max-frames {max_frames}: give at least one frame")
    if not (math.isfinite(lighting) and 0 < lighting <= 10):
        raise ConfigError(f"--lighting {lighting}: give a light level in (0, 10]")
    if not 1 <= jpeg_quality <= 100:
        raise ConfigError(f"--jpeg-quality {jpeg_quality}: give 1..100")


def check_record_output(out_path: str | Path, fmt: str, force: bool) -> Path:
    """The output path, checked before any work: never a user's folder or file without ``force``,
    and with ``force`` only a recording (a file, or a ROS 2 bag folder)."""
    out = Path(out_path).absolute()
    recover(out)
    if out.exists() or out.is_symlink():
        if not force:
            raise OutputError(f"--out {out_path} already exists; pass --force to replace it (once the new recording is complete)")
        if fmt == "ros2-mcap":
            if not out.is_dir() or (any(out.iterdir()) and not (out / "metadata.yaml").is_file()):
                raise OutputError(f"--out {out_path} exists and is not a ROS 2 bag folder; --force only replaces "
                                  f"recordings, remove it yourself or choose another path")
        elif out.is_dir():
            raise OutputError(f"--out {out_path} is a folder; a {fmt} recording is a file")
    check_output_path(out, what="--out", is_dir=fmt == "ros2-mcap")
    return out


class _Handles:
    """The sink's topic handles, one per published topic."""

    def __init__(self, sink, compressed: bool) -> None:
        self.rgb_topic = TOPIC_RGB_COMPRESSED if compressed else TOPIC_RGB
        self.world = sink.add(TOPIC_WORLD, STRING, latched=True)
        self.static = sink.add(TOPIC_TF_STATIC, TF, latched=True)
        self.tf = sink.add(TOPIC_TF, TF)
        self.odom = sink.add(TOPIC_ODOM, ODOMETRY)
        self.scan = sink.add(TOPIC_SCAN, SCAN)
        self.info = sink.add(TOPIC_INFO, CAMERA_INFO)
        self.rgb = sink.add(self.rgb_topic, COMPRESSED if compressed else IMAGE)
        self.depth = sink.add(TOPIC_DEPTH, IMAGE)
        self.gt = sink.add(TOPIC_GT, STRING)
        self.instr = sink.add(TOPIC_INSTRUCTION, STRING)


class _Recording:
    """One recording's event loop: odometry, lidar and camera ticks on one simulated clock, messages
    queued by log time and written once nothing can overtake them any more."""

    JITTER = {"odom": 0.2e6, "lidar": 0.3e6, "camera": 0.8e6}  # header stamp jitter sigma, ns

    def __init__(self, sim: Simulator, follower: RouteFollower, sink, rng_time, instr: list[Instruction], start_ns: int,
                 compressed: bool, jpeg_quality: int, noise: bool, renders: ThreadPoolExecutor, *,
                 rates: tuple[float, float, float], duration_s: float | None, size: tuple[int, int]) -> None:
        self.sim, self.follower, self.sink, self.M = sim, follower, sink, sink.msgs
        self.rng_time, self.instr, self.start_ns = rng_time, instr, start_ns
        self.compressed, self.jpeg_quality, self.noise, self.renders = compressed, jpeg_quality, noise, renders
        self.h = _Handles(sink, compressed)
        self.queue: list = []
        self.counter = 0
        odom_hz, lidar_hz, camera_hz = rates
        self.periods = {"odom": 1e9 / odom_hz, "lidar": 1e9 / lidar_hz, "camera": 1e9 / camera_hz}
        self.index = {"odom": 0, "lidar": 0, "camera": 0}
        self.scan_time = 1.0 / lidar_hz
        self.instr_i = 0
        self.last_instr_ns = start_ns + int(round(instr[-1].t_s * 1e9)) if instr else start_ns
        self.stop_ns = None if duration_s is None else start_ns + int(round(duration_s * 1e9))
        self.route_done_ns: int | None = None
        self.last_tf_ns = -1
        self.collided, self.stuck_at = False, None
        self.frames = 0
        self.v_cmd, self.w_cmd = 0.0, 0.0
        # placeholders with the images' shapes and dtypes: the messages' fields are set from them, the data later
        width, height = size
        self.rgb_shape = np.zeros((height, width, 3), np.uint8)
        self.depth_shape = np.zeros((height, width), np.uint16)

    # -- the queue ------------------------------------------------------------------------------
    def emit(self, handle, log_ns: int, msg) -> None:
        heapq.heappush(self.queue, (int(log_ns), self.counter, handle, msg))
        self.counter += 1

    def flush(self, before_ns: int | None) -> None:
        while self.queue and (before_ns is None or self.queue[0][0] < before_ns):
            log_ns, _, handle, msg = heapq.heappop(self.queue)
            self.sink.write(handle, log_ns, msg.resolve() if isinstance(msg, _Pending) else msg)

    # -- the clock --------------------------------------------------------------------------------
    def next_stamp(self, kind: str) -> int:
        k = self.index[kind]
        jit = self.JITTER[kind]
        j = float(np.clip(self.rng_time.normal(0.0, jit), -3 * jit, 3 * jit)) if self.noise else 0.0
        return self.start_ns + int(round(k * self.periods[kind] + (j if k else 0.0)))

    def end_ns(self) -> int | None:
        if self.stop_ns is None and self.route_done_ns is not None:
            return max(self.route_done_ns + 1_000_000_000, self.last_instr_ns + 2_000_000_000)
        return self.stop_ns

    def run(self, max_frames: int | None, advance) -> None:
        pending = {kind: self.next_stamp(kind) for kind in self.periods}
        on = {"odom": self.on_odom, "lidar": self.on_lidar, "camera": self.on_camera}
        while True:
            kind = min(pending, key=lambda k: (pending[k], k))
            t_ns = pending[kind]
            self.instructions_due(t_ns)
            end_ns = self.end_ns()
            if (end_ns is not None and t_ns > end_ns) or (max_frames is not None and self.frames >= max_frames):
                break
            if t_ns > self.sim.clock_ns:
                self.advance_sim(t_ns)
            on[kind](t_ns)
            if kind == "camera":
                advance(1)
            self.index[kind] += 1
            pending[kind] = self.next_stamp(kind)
            self.flush(t_ns - FLUSH_LAG_NS)
        self.flush(None)  # instructions due after the end are not part of this (shorter) run

    def instructions_due(self, t_ns: int) -> None:
        while self.instr_i < len(self.instr) and self.start_ns + int(round(self.instr[self.instr_i].t_s * 1e9)) <= t_ns:
            it_ns = self.start_ns + int(round(self.instr[self.instr_i].t_s * 1e9))
            self.emit(self.h.instr, it_ns, self.M.string(self.instr[self.instr_i].text))
            self.instr_i += 1

    def advance_sim(self, t_ns: int) -> None:
        """Integrate the robot up to ``t_ns``; a robot blocked too long gives its route up."""
        sim = self.sim
        sim.advance(self.v_cmd, self.w_cmd, (t_ns - sim.clock_ns) / 1e9)
        sim.clock_ns = t_ns  # exact integer clock despite float seconds
        x, y, _ = sim._true
        if sim.collided:
            self.collided = True
            if self.stuck_at is None:
                self.stuck_at = (t_ns, x, y)
        if self.stuck_at is not None:
            if math.hypot(x - self.stuck_at[1], y - self.stuck_at[2]) > 0.1:
                self.stuck_at = None  # it got free
            elif t_ns - self.stuck_at[0] > STUCK_NS and not self.follower.done:
                self.follower.done, self.follower.stuck = True, True  # give up the route; the run ends as usual

    def tf_once(self, t_ns: int) -> None:
        """One /tf per stamp: a camera tick may coincide with an odometry tick."""
        if t_ns != self.last_tf_ns:
            self.emit(self.h.tf, t_ns + 1_000_000, _tf_msg(self.M, self.sim, t_ns))
            self.last_tf_ns = t_ns

    # -- the sensors ------------------------------------------------------------------------------
    def on_odom(self, t_ns: int) -> None:
        sim = self.sim
        x, y, yaw = sim._true
        self.v_cmd, self.w_cmd = self.follower.command(x, y, yaw, self.periods["odom"] / 1e9)
        if self.follower.done and self.route_done_ns is None:
            self.route_done_ns = t_ns
        v, w = sim.velocity
        self.emit(self.h.odom, t_ns + 1_000_000, self.M.odometry(t_ns, sim.odom_pose, v, w))
        self.tf_once(t_ns)

    def on_lidar(self, t_ns: int) -> None:
        self.emit(self.h.scan, t_ns + 2_000_000, self.M.scan(self.sim.scan(), cam.LASER_FRAME, self.scan_time))

    def on_camera(self, t_ns: int) -> None:
        # The render (and what is derived from its pixels: JPEG, depth in mm, ground truth) runs in
        # one worker thread, in frame order, so it uses the renderer's generator exactly as a
        # sequential loop would; the main thread meanwhile steps odometry and lidar. Messages are
        # built here, in the same order as ever (header seq numbers), and get their pixel data when
        # they are written, at most FLUSH_LAG_NS later.
        sim, M, h = self.sim, self.M, self.h
        job = self.renders.submit(_camera_payload, sim, t_ns, sim.true_camera_pose, sim.true_pose, self.compressed, self.jpeg_quality)
        lat = t_ns + 10_000_000 + int(self.rng_time.integers(0, 3_000_000))
        self.tf_once(t_ns)
        self.emit(h.info, lat, M.camera_info(t_ns, cam.OPTICAL_FRAME, sim.intrinsics))
        if self.compressed:
            rgb_msg = M.compressed(t_ns, cam.OPTICAL_FRAME, b"", h.rgb_topic)
        else:
            rgb_msg = M.image(t_ns, cam.OPTICAL_FRAME, self.rgb_shape, "rgb8", h.rgb_topic)
        depth_msg = M.image(t_ns, cam.OPTICAL_FRAME, self.depth_shape, "16UC1", TOPIC_DEPTH)
        self.emit(h.rgb, lat, _Pending(job, rgb_msg, 0))
        self.emit(h.depth, lat + 500_000, _Pending(job, depth_msg, 1))
        self.emit(h.gt, lat, _Pending(job, M.string(""), 2))
        self.frames += 1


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
