"""The closed-loop simulated Husky: kinematics, drifting wheel odometry, RGB-D camera and lidar.

``Simulator(world, seed=...)`` holds the true pose (map <- base_link) and the wheel odometry
(odom <- base_link, starting at the identity: the odom frame is the start pose). ``advance`` moves
the robot as a unicycle within the Husky A200's limits; a move whose end pose would overlap an
obstacle, a floor object or leave the bounds is stopped where it was. ``frame`` renders at the
current clock: the pixels come from the true pose, the poses in the Frame are the robot's belief
(the start pose composed with odometry), and ``ground_truth`` carries the truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..messages import Frame, LaserScan
from ..transforms import Transform, wrap_angle
from .camera import camera_in_base, default_intrinsics
from .lidar import Lidar
from .render import RenderResult, Renderer, SceneModel
from .world import WorldSpec, _rect_corners, rects_overlap

MAX_V = 1.0  # m/s, Husky A200
MAX_W = 2.0  # rad/s
FOOTPRINT = (0.99, 0.67)  # Husky A200 length x width, metres
SUBSTEP_S = 0.05  # collision checks at least this often along a motion
TAKEN_Z_M = -5.0  # where a taken object goes: under the floor slab, out of every camera ray and lidar beam


@dataclass(frozen=True)
class OdometryNoise:
    """Wheel odometry error model: per-run systematic errors plus per-step random ones."""

    scale_sigma: float = 0.01  # systematic wheel-radius error, fraction of distance
    yaw_bias_sigma: float = 0.01  # systematic heading drift, rad per metre travelled
    trans_sigma: float = 0.003  # random walk, metres per sqrt(metre) travelled
    rot_sigma: float = 0.003  # random walk, radians per sqrt(radian turned) (plus a little per metre)


def ground_truth_dict(world: WorldSpec, stamp_ns: int, robot: Transform, camera: Transform, render: RenderResult) -> dict:
    """The /sim/ground_truth payload for one camera frame (poses map-frame truth)."""
    visible = [
        {"id": o.id, "class": o.class_name, "box": list(render.boxes[o.id]), "pixels": render.visible_pixels[o.id]}
        for o in world.objects
        if o.id in render.visible_pixels
    ]
    return {"stamp_ns": int(stamp_ns), "robot_pose": _r7(robot), "camera_pose": _r7(camera), "visible": visible}


def _r7(t: Transform) -> list[float]:
    return [float(v) for v in t.as_pose7()]


class Simulator:
    def __init__(self, world: WorldSpec, *, seed: int = 0, width: int = 320, height: int = 240, noise: bool = True,
                 odometry_noise: OdometryNoise | None = None, start_ns: int = 0, lighting: float = 1.0) -> None:
        self.world = world
        self.noise = noise
        ss = np.random.SeedSequence(int(seed))
        r_render, r_lidar, r_odom = (np.random.default_rng(s) for s in ss.spawn(3))
        self.model = SceneModel(world)
        self.intrinsics = default_intrinsics(width, height)
        self.renderer = Renderer(world, self.intrinsics, seed=int(r_render.integers(2**63)), noise=noise, model=self.model)
        self.lidar = Lidar(world, seed=int(r_lidar.integers(2**63)), noise=noise, model=self.model)
        self._rng = r_odom
        self.odometry_noise = odometry_noise if odometry_noise is not None else (OdometryNoise() if noise else OdometryNoise(0, 0, 0, 0))
        n = self.odometry_noise
        self._scale_err = float(self._rng.normal(0.0, n.scale_sigma)) if n.scale_sigma else 0.0
        self._yaw_bias = float(self._rng.normal(0.0, n.yaw_bias_sigma)) if n.yaw_bias_sigma else 0.0
        self.lighting = lighting
        s = world.robot_start
        self._true = [s.x, s.y, s.yaw]
        self._odom = [0.0, 0.0, 0.0]
        self.start_pose = s.transform()
        self.clock_ns = int(start_ns)
        self.start_ns = int(start_ns)
        self.velocity = (0.0, 0.0)  # commanded and achieved (v, w) of the last advance
        self.collided = False
        self.distance_m = 0.0
        self._robot_r = math.hypot(*FOOTPRINT) / 2
        self.taken: list[str] = []  # objects the arm took (``take``), in order
        self._collision_shapes()

    def _collision_shapes(self) -> None:
        """The footprints the body can hit: obstacles and the objects on the floor (not the taken ones)."""
        w = self.world
        self._obstacle_rects = [o.footprint() for o in w.obstacles] + [
            o.footprint() for o in w.objects if o.parent is None and o.id not in self.taken]
        # broad phase: bounding circles, so the exact test runs only for the few things nearby
        self._rect_c = np.array([r.mean(0) for r in self._obstacle_rects]).reshape(-1, 2)
        self._rect_r = np.array([np.linalg.norm(r - r.mean(0), axis=1).max() for r in self._obstacle_rects])

    # --- state ----------------------------------------------------------------------------------
    @property
    def true_pose(self) -> Transform:
        """map <- base_link, the truth."""
        return Transform.from_xy_yaw(*self._true)

    @property
    def odom_pose(self) -> Transform:
        """odom <- base_link from wheel odometry (drifts)."""
        return Transform.from_xy_yaw(*self._odom)

    @property
    def believed_pose(self) -> Transform:
        """map <- base_link as the robot believes it: the start pose composed with odometry."""
        return self.start_pose @ self.odom_pose

    @property
    def map_to_odom(self) -> Transform:
        """map <- odom: the correction a perfect localizer publishes so map <- base_link is the truth."""
        return self.true_pose @ self.odom_pose.inverse()

    @property
    def true_camera_pose(self) -> Transform:
        return self.true_pose @ camera_in_base()

    # --- motion ---------------------------------------------------------------------------------
    def collides(self, x: float, y: float, yaw: float) -> bool:
        fp = _rect_corners(x, y, yaw, *FOOTPRINT)
        xmin, ymin, xmax, ymax = self.world.bounds
        if fp[:, 0].min() < xmin or fp[:, 0].max() > xmax or fp[:, 1].min() < ymin or fp[:, 1].max() > ymax:
            return True
        if not len(self._rect_r):
            return False
        near = np.flatnonzero(np.hypot(self._rect_c[:, 0] - x, self._rect_c[:, 1] - y) < self._rect_r + self._robot_r)
        return any(rects_overlap(fp, self._obstacle_rects[i]) for i in near)

    def advance(self, v_mps: float, w_radps: float, dt_s: float) -> bool:
        """Drive at (v, w), clamped to the Husky's limits, for ``dt_s`` seconds; False if a collision stopped it."""
        v = float(np.clip(v_mps, -MAX_V, MAX_V))
        w = float(np.clip(w_radps, -MAX_W, MAX_W))
        dt_ns = int(round(dt_s * 1e9))
        if dt_ns < 0:
            raise ValueError("dt_s must be non-negative")
        n = max(1, int(math.ceil(dt_s / SUBSTEP_S)))
        h = dt_s / n
        ok = True
        for _ in range(n):
            nxt = _unicycle(self._true, v, w, h)
            if (v or w) and self.collides(*nxt):
                ok = False
                break
            self._true = nxt
            self._odometry(v * h, w * h)
        self.collided = not ok
        self.velocity = (v, w) if ok else (0.0, 0.0)
        self.clock_ns += dt_ns
        return ok

    def _odometry(self, ds: float, dth: float) -> None:
        """Integrate one measured wheel increment, with the error model."""
        n = self.odometry_noise
        if ds == 0.0 and dth == 0.0:
            return
        self.distance_m += abs(ds)
        mds = ds * (1.0 + self._scale_err)
        mth = dth + self._yaw_bias * abs(ds)
        if n.trans_sigma:
            mds += self._rng.normal(0.0, n.trans_sigma * math.sqrt(abs(ds)))
        if n.rot_sigma:
            mth += self._rng.normal(0.0, n.rot_sigma * (math.sqrt(abs(dth)) + 0.3 * math.sqrt(abs(ds))))
        self._odom = _unicycle_step(self._odom, mds, mth)

    def set_clock(self, stamp_ns: int) -> None:
        """Move the clock without motion (idle time)."""
        if stamp_ns < self.clock_ns:
            raise ValueError("the clock cannot go backwards")
        self.clock_ns = int(stamp_ns)
        self.velocity = (0.0, 0.0)

    # --- the arm --------------------------------------------------------------------------------
    def take(self, object_id: str) -> bool:
        """The arm took ``object_id`` (a retrieve or pickup that succeeded): from now on the cameras and
        the lidar no longer see it where it was, and the body no longer hits it, as a real robot's would
        not see the ball it stowed (left in place, the detectors took the retrieved ball in its box for
        something else in the next task). The object keeps its place in ``world.objects`` (render ids
        index it), moved out of sight under the floor. False for an id the world does not hold or one
        taken already."""
        objs = list(self.world.objects)
        i = next((k for k, o in enumerate(objs) if o.id == object_id), None)
        if i is None or object_id in self.taken:
            return False
        o = objs[i]
        objs[i] = replace(o, position=(o.position[0], o.position[1], TAKEN_Z_M))
        self.world = replace(self.world, objects=tuple(objs))
        self.model = SceneModel(self.world)
        self.renderer.use_model(self.model)
        self.lidar.use_model(self.model)
        self.taken.append(object_id)
        self._collision_shapes()
        return True

    # --- sensing --------------------------------------------------------------------------------
    def render(self) -> RenderResult:
        return self.renderer.render(self.true_camera_pose, lighting=self.lighting)

    def scan(self) -> LaserScan:
        return self.lidar.scan(self.true_pose, self.clock_ns)

    def frame(self, *, render: RenderResult | None = None, scan: LaserScan | None = None, index: int = -1) -> Frame:
        """The camera frame at the current clock: truth pixels, believed poses, ground truth attached."""
        res = render if render is not None else self.render()
        stamp = self.clock_ns
        gt = ground_truth_dict(self.world, stamp, self.true_pose, self.true_camera_pose, res)
        base = self.believed_pose
        return Frame(
            stamp_ns=stamp,
            intrinsics=self.intrinsics,
            camera_pose=base @ camera_in_base(),
            base_pose=base,
            rgb_source=res.rgb,
            depth_source=res.depth,
            scan=scan if scan is not None else self.scan(),
            ground_truth=gt,
            index=index,
        )


def _unicycle(p, v: float, w: float, dt: float) -> list[float]:
    return _unicycle_step(p, v * dt, w * dt)


def _unicycle_step(p, ds: float, dth: float) -> list[float]:
    """Exact arc integration: move ``ds`` along a circular arc turning ``dth``."""
    x, y, th = p
    if abs(dth) < 1e-9:
        x += ds * math.cos(th + dth / 2)
        y += ds * math.sin(th + dth / 2)
    else:
        r = ds / dth
        x += r * (math.sin(th + dth) - math.sin(th))
        y -= r * (math.cos(th + dth) - math.cos(th))
    return [x, y, wrap_angle(th + dth)]
