"""Small synthetic Husky logs for the ingest tests, written with rosbags' and mcap's own writers.

The robot drives along +x at ``SPEED`` m/s; odom -> base_link at 50 Hz, map -> odom a fixed
correction at 10 Hz, the static chain base_link -> camera_link -> camera_color_optical_frame and
base_link -> laser; camera 10 Hz stamped ``CAM_OFFSET_NS`` after the TF samples (so poses must be
interpolated); depth shares the colour stamp. Expected poses follow from ``expected_*``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from rosbags.typesys import Stores, get_typestore

from toolkit.transforms import Transform, quat_from_rpy

SPEED = 0.5
W, H = 32, 24
CAM_HZ, ODOM_HZ = 10, 50
CAM_OFFSET_NS = 7_000_000
T0 = 1_700_000_000 * 1_000_000_000  # epoch-like header clock
MAP_ODOM = Transform((1.0, 2.0, 0.0), (0.0, 0.0, math.sin(0.1), math.cos(0.1)))
BASE_CAMLINK = Transform((0.3, 0.0, 0.8), quat_from_rpy(0.0, 0.4, 0.0))
CAMLINK_OPT = Transform((0.0, 0.0, 0.0), (-0.5, 0.5, -0.5, 0.5))
BASE_LASER = Transform((0.2, 0.0, 0.3))


def odom_base(t_ns: int) -> Transform:
    s = (t_ns - T0) / 1e9
    return Transform((SPEED * s, 0.0, 0.0))


def expected_camera(t_ns: int) -> Transform:
    return MAP_ODOM @ odom_base(t_ns) @ BASE_CAMLINK @ CAMLINK_OPT


def camera_stamps(duration_s: float) -> list[int]:
    n = int(duration_s * CAM_HZ)
    return [T0 + CAM_OFFSET_NS + i * 1_000_000_000 // CAM_HZ for i in range(n)]


class _Builder:
    def __init__(self, ros: int) -> None:
        self.ros = ros
        self.ts = get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)
        if "tf2_msgs/msg/TFMessage" not in self.ts.types:  # the Noetic store lacks tf2_msgs
            from rosbags.typesys import get_types_from_msg

            self.ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
        self.T = self.ts.types

    def header(self, t: int, frame: str):
        stamp = self.T["builtin_interfaces/msg/Time"](sec=t // 1_000_000_000, nanosec=t % 1_000_000_000)
        if self.ros == 1:
            return self.T["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
        return self.T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def tfs(self, t: int, parent: str, child: str, tr: Transform):
        T = self.T
        x, y, z = tr.translation
        qx, qy, qz, qw = tr.rotation
        return T["geometry_msgs/msg/TransformStamped"](
            header=self.header(t, parent), child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
                rotation=T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw)))

    def tf_msg(self, items):
        return self.T["tf2_msgs/msg/TFMessage"](transforms=[self.tfs(*i) for i in items])

    def image(self, t: int, frame: str, enc: str, px: np.ndarray, *, bad: bool = False):
        data = px.tobytes()
        h, w = px.shape[:2]
        if bad:
            data = data[:30]
        step = w * (px.shape[2] if px.ndim == 3 else 1) * px.dtype.itemsize
        return self.T["sensor_msgs/msg/Image"](header=self.header(t, frame), height=h, width=w, encoding=enc,
                                                is_bigendian=0, step=step, data=np.frombuffer(data, np.uint8))

    def camera_info(self, t: int):
        T = self.T
        k = np.array([30.0, 0, 15.5, 0, 30.0, 11.5, 0, 0, 1])
        p = np.array([30.0, 0, 15.5, 0, 0, 30.0, 11.5, 0, 0, 0, 1, 0])
        roi = T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        kw = dict(header=self.header(t, "camera_color_optical_frame"), height=H, width=W, distortion_model="plumb_bob",
                  binning_x=0, binning_y=0, roi=roi)
        if self.ros == 1:
            kw.update(D=np.zeros(5), K=k, R=np.eye(3).ravel(), P=p)
        else:
            kw.update(d=np.zeros(5), k=k, r=np.eye(3).ravel(), p=p)
        return T["sensor_msgs/msg/CameraInfo"](**kw)

    def odometry(self, t: int):
        T = self.T
        tr = odom_base(t)
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=tr.translation[0], y=0.0, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
        vec = T["geometry_msgs/msg/Vector3"]
        return T["nav_msgs/msg/Odometry"](
            header=self.header(t, "odom"), child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](linear=vec(x=SPEED, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)),
                covariance=np.zeros(36)))

    def scan(self, t: int):
        r = np.linspace(1.0, 2.0, 90).astype(np.float32)
        return self.T["sensor_msgs/msg/LaserScan"](
            header=self.header(t, "laser"), angle_min=-1.0, angle_max=1.0, angle_increment=2.0 / 89,
            time_increment=0.0, scan_time=0.1, range_min=0.1, range_max=10.0, ranges=r, intensities=np.zeros(0, np.float32))

    def string(self, text: str):
        return self.T["std_msgs/msg/String"](data=text)


def color_pixels(i: int) -> np.ndarray:
    px = np.zeros((H, W, 3), np.uint8)
    px[..., 0] = (i * 10) % 256  # red channel encodes the frame number
    px[..., 1] = np.arange(W, dtype=np.uint8)[None, :] * 4
    px[..., 2] = 200
    return px


def depth_pixels(i: int) -> np.ndarray:
    d = np.full((H, W), 1000 + 10 * i, np.uint16)
    d[0, 0] = 0
    return d


def messages(ros: int, duration_s: float = 2.0, *, bad_image_at: int | None = None, world: dict | None = None,
             instruction: str = "retrieve the ball inside the box", compressed: bool = False):
    """(topic, msgtype, log_time_ns, msg) in log-time order; log time = header stamp + 2 ms transport."""
    b = _Builder(ros)
    out = []
    lat = 2_000_000
    out.append(("/tf_static", "tf2_msgs/msg/TFMessage", T0, b.tf_msg([
        (T0, "base_link", "camera_link", BASE_CAMLINK),
        (T0, "camera_link", "camera_color_optical_frame", CAMLINK_OPT),
        (T0, "base_link", "laser", BASE_LASER)])))
    if world is not None:
        out.append(("/sim/world", "std_msgs/msg/String", T0 + 1, b.string(json.dumps(world))))
    n_odom = int(duration_s * ODOM_HZ) + 1
    for i in range(n_odom):
        t = T0 + i * 1_000_000_000 // ODOM_HZ
        out.append(("/odometry/filtered", "nav_msgs/msg/Odometry", t + lat, b.odometry(t)))
        items = [(t, "odom", "base_link", odom_base(t))]
        if i % 5 == 0:
            items.append((t, "map", "odom", MAP_ODOM))
        out.append(("/tf", "tf2_msgs/msg/TFMessage", t + lat, b.tf_msg(items)))
    for i, t in enumerate(camera_stamps(duration_s)):
        if compressed:
            import cv2

            ok, enc = cv2.imencode(".jpg", color_pixels(i)[..., ::-1])
            msg = b.T["sensor_msgs/msg/CompressedImage"](header=b.header(t, "camera_color_optical_frame"), format="jpeg",
                                                         data=np.frombuffer(enc.tobytes(), np.uint8))
            out.append(("/camera/color/image_raw/compressed", "sensor_msgs/msg/CompressedImage", t + lat, msg))
        else:
            out.append(("/camera/color/image_raw", "sensor_msgs/msg/Image", t + lat,
                        b.image(t, "camera_color_optical_frame", "rgb8", color_pixels(i), bad=(i == bad_image_at))))
        out.append(("/camera/aligned_depth_to_color/image_raw", "sensor_msgs/msg/Image", t + lat,
                    b.image(t, "camera_color_optical_frame", "16UC1", depth_pixels(i))))
        out.append(("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo", t + lat, b.camera_info(t)))
        out.append(("/scan", "sensor_msgs/msg/LaserScan", t + lat + 1_000_000, b.scan(t + 1_000_000)))
        gt = {"stamp_ns": t, "robot_pose": (MAP_ODOM @ odom_base(t)).as_pose7(),
              "camera_pose": expected_camera(t).as_pose7(), "visible": []}
        out.append(("/sim/ground_truth", "std_msgs/msg/String", t + lat, b.string(json.dumps(gt))))
    out.append(("/instruction", "std_msgs/msg/String", T0 + 500_000_000 + lat, b.string(instruction)))
    out.sort(key=lambda m: m[2])
    return b, out


def write_ros1(path: Path, *, compression: str | None = None, split: int = 1, chunk_bytes: int = 16 * 1024,
               **kw) -> list[Path]:
    """A ROS1 bag (or ``split`` bags dividing the messages in time) with the Husky topics."""
    from rosbags.rosbag1 import Writer

    b, msgs = messages(1, **kw)
    paths = [path] if split == 1 else [path.with_name(f"{path.stem}_{i}.bag") for i in range(split)]
    bounds = np.linspace(0, len(msgs), split + 1).astype(int)
    for k, p in enumerate(paths):
        w = Writer(p)
        w.chunk_threshold = chunk_bytes  # many small chunks, so damage tests can lose only some
        if compression:
            w.set_compression(getattr(Writer.CompressionFormat, compression.upper()))
        with w:
            conns = {}
            for topic, typ, t, msg in msgs[bounds[k]:bounds[k + 1]]:
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, typ, typestore=b.ts)
                w.write(conns[topic], t, b.ts.serialize_ros1(msg, typ))
    return paths


def write_ros2(path: Path, *, storage: str = "sqlite3", **kw) -> Path:
    from rosbags.rosbag2 import StoragePlugin, Writer

    b, msgs = messages(2, **kw)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns = {}
        for topic, typ, t, msg in msgs:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=b.ts)
            w.write(conns[topic], t, b.ts.serialize_cdr(msg, typ))
    return path


def write_mcap(path: Path, *, ros: int = 2, chunk_size: int = 64 * 1024, **kw) -> Path:
    """A standalone MCAP file with ROS 1 (ros1msg) or ROS 2 (ros2msg) schemas."""
    from mcap.writer import Writer

    b, msgs = messages(ros, **kw)
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=chunk_size)
        w.start(profile="ros1" if ros == 1 else "ros2", library="aptk-tests")
        chans = {}
        for topic, typ, t, msg in msgs:
            if topic not in chans:
                text, _ = b.ts.generate_msgdef(typ, ros_version=ros)
                name = typ.replace("/msg/", "/") if ros == 1 else typ
                sid = w.register_schema(name=name, encoding="ros1msg" if ros == 1 else "ros2msg", data=text.encode())
                chans[topic] = w.register_channel(topic=topic, message_encoding="ros1" if ros == 1 else "cdr", schema_id=sid)
            data = b.ts.serialize_ros1(msg, typ) if ros == 1 else b.ts.serialize_cdr(msg, typ)
            w.add_message(channel_id=chans[topic], log_time=t, publish_time=t, data=bytes(data))
        w.finish()
    return path


def opts(**kw):
    """IngestOptions for tests: quiet, two encoder threads, datasets without frames kept."""
    from toolkit.ingest.core import IngestOptions

    kw.setdefault("quiet", True)
    kw.setdefault("workers", 2)
    kw.setdefault("allow_empty", True)  # many fixtures have no camera; the refusal is tested on its own
    return IngestOptions(**kw)
