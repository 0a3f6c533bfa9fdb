"""ROS message construction for the recorder, for ROS 1 (Noetic) and ROS 2 (Humble) type stores.

The two differ in Header (ROS 1 has ``seq``) and CameraInfo field case (``K`` vs ``k``); the rest is
shared. Messages are rosbags dataclasses; ``serialize`` gives ROS 1 bytes or CDR.
"""

from __future__ import annotations

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from ..messages import CameraIntrinsics, LaserScan
from ..transforms import Transform

IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
ODOMETRY = "nav_msgs/msg/Odometry"
TF = "tf2_msgs/msg/TFMessage"
SCAN = "sensor_msgs/msg/LaserScan"
STRING = "std_msgs/msg/String"

_ODOM_POSE_COV = np.diag([0.01, 0.01, 1e6, 1e6, 1e6, 0.03]).ravel()
_ODOM_TWIST_COV = np.diag([0.002, 0.002, 1e6, 1e6, 1e6, 0.01]).ravel()


class RosMessages:
    def __init__(self, ros_version: int) -> None:
        self.ros1 = ros_version == 1
        self.ts = get_typestore(Stores.ROS1_NOETIC if self.ros1 else Stores.ROS2_HUMBLE)
        if TF not in self.ts.types:  # rosbags' Noetic store lacks tf2_msgs; its definition is one line
            self.ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", TF))
        t = self.ts.types
        self.T = t
        self._seq: dict[str, int] = {}

    def serialize(self, msg, msgtype: str) -> bytes:
        if self.ros1:
            return bytes(self.ts.serialize_ros1(msg, msgtype))
        return bytes(self.ts.serialize_cdr(msg, msgtype))

    def msgdef(self, msgtype: str) -> str:
        return self.ts.generate_msgdef(msgtype, ros_version=1 if self.ros1 else 2)[0]

    # --- building blocks ------------------------------------------------------------------------
    def time(self, ns: int):
        return self.T["builtin_interfaces/msg/Time"](sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))

    def header(self, ns: int, frame_id: str, seq_key: str | None = None):
        if self.ros1:
            key = seq_key or frame_id
            seq = self._seq.get(key, 0)
            self._seq[key] = seq + 1
            return self.T["std_msgs/msg/Header"](seq=seq, stamp=self.time(ns), frame_id=frame_id)
        return self.T["std_msgs/msg/Header"](stamp=self.time(ns), frame_id=frame_id)

    def _vec3(self, v):
        return self.T["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def _quat(self, q):
        return self.T["geometry_msgs/msg/Quaternion"](x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))

    def transform_stamped(self, ns: int, parent: str, child: str, tf: Transform):
        T = self.T
        return T["geometry_msgs/msg/TransformStamped"](
            header=self.header(ns, parent, seq_key=f"tf:{parent}:{child}"),
            child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](translation=self._vec3(tf.translation), rotation=self._quat(tf.rotation)),
        )

    # --- messages -------------------------------------------------------------------------------
    def tf(self, items: list[tuple[int, str, str, Transform]]):
        return self.T[TF](transforms=[self.transform_stamped(ns, p, c, t) for ns, p, c, t in items])

    def image(self, ns: int, frame_id: str, data: np.ndarray, encoding: str, topic: str):
        h, w = data.shape[:2]
        step = int(data.strides[0])
        return self.T[IMAGE](header=self.header(ns, frame_id, topic), height=h, width=w, encoding=encoding,
                             is_bigendian=0, step=step, data=np.ascontiguousarray(data).reshape(-1).view(np.uint8))

    def compressed(self, ns: int, frame_id: str, jpeg: bytes, topic: str):
        return self.T[COMPRESSED](header=self.header(ns, frame_id, topic), format="rgb8; jpeg compressed bgr8",
                                  data=np.frombuffer(jpeg, np.uint8))

    def camera_info(self, ns: int, frame_id: str, k: CameraIntrinsics):
        K = np.array([k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1], float)
        R = np.eye(3).ravel()
        P = np.array([k.fx, 0, k.cx, 0, 0, k.fy, k.cy, 0, 0, 0, 1, 0], float)
        D = np.zeros(5)
        roi = self.T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        fields = {"D": D, "K": K, "R": R, "P": P} if self.ros1 else {"d": D, "k": K, "r": R, "p": P}
        return self.T[CAMERA_INFO](header=self.header(ns, frame_id, "camera_info"), height=k.height, width=k.width,
                                   distortion_model="plumb_bob", binning_x=0, binning_y=0, roi=roi, **fields)

    def odometry(self, ns: int, pose: Transform, v: float, w: float):
        T = self.T
        p = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=pose.translation[0], y=pose.translation[1], z=pose.translation[2]),
                                         orientation=self._quat(pose.rotation))
        tw = T["geometry_msgs/msg/Twist"](linear=self._vec3((v, 0.0, 0.0)), angular=self._vec3((0.0, 0.0, w)))
        return T[ODOMETRY](
            header=self.header(ns, "odom", "odometry"),
            child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=p, covariance=_ODOM_POSE_COV.copy()),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=_ODOM_TWIST_COV.copy()),
        )

    def scan(self, scan: LaserScan, frame_id: str, scan_time: float):
        n = len(scan.ranges)
        return self.T[SCAN](
            header=self.header(scan.stamp_ns, frame_id, "scan"),
            angle_min=float(scan.angle_min),
            angle_max=float(scan.angle_min + scan.angle_increment * (n - 1)),
            angle_increment=float(scan.angle_increment),
            time_increment=float(scan_time / (n * 4 / 3)),  # the UTM-30LX sweeps 360 degrees per scan time
            scan_time=float(scan_time),
            range_min=float(scan.range_min),
            range_max=float(scan.range_max),
            ranges=np.asarray(scan.ranges, np.float32),
            intensities=np.zeros(0, np.float32),
        )

    def string(self, text: str):
        return self.T[STRING](data=text)
