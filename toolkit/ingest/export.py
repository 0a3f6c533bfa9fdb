"""``--mcap``: the synchronized frame stream as an MCAP file with ROS 2 schemas (Foxglove, ``rerun x.mcap``).

Per kept frame, at its stamp: the colour image (CompressedImage passing PNG/JPEG bytes through, or
Image for raw), aligned depth (Image 16UC1, mm), CameraInfo, /tf with pose_frame -> base_link and
pose_frame -> camera optical frame, Odometry when the log had it, LaserScan when matched; and the
instructions as std_msgs/String.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..dataset.reader import Dataset, RowReader, decode_depth
from ..dataset.format import stream_path

TOPICS = {
    "color_compressed": ("/camera/color/image_raw/compressed", "sensor_msgs/msg/CompressedImage"),
    "color_raw": ("/camera/color/image_raw", "sensor_msgs/msg/Image"),
    "depth": ("/camera/aligned_depth_to_color/image_raw", "sensor_msgs/msg/Image"),
    "camera_info": ("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo"),
    "tf": ("/tf", "tf2_msgs/msg/TFMessage"),
    "odometry": ("/odometry/filtered", "nav_msgs/msg/Odometry"),
    "scan": ("/scan", "sensor_msgs/msg/LaserScan"),
    "instruction": ("/instruction", "std_msgs/msg/String"),
}


class _Msgs:
    def __init__(self) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.ts = get_typestore(Stores.ROS2_HUMBLE)
        T = self.ts.types
        self.Time, self.Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
        self.T = T

    def header(self, stamp_ns: int, frame: str):
        return self.Header(stamp=self.Time(sec=int(stamp_ns // 1_000_000_000), nanosec=int(stamp_ns % 1_000_000_000)), frame_id=frame)

    def tf(self, stamp_ns: int, parent: str, child: str, p7):
        T = self.T
        return T["geometry_msgs/msg/TransformStamped"](
            header=self.header(stamp_ns, parent),
            child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=p7[0], y=p7[1], z=p7[2]),
                rotation=T["geometry_msgs/msg/Quaternion"](x=p7[3], y=p7[4], z=p7[5], w=p7[6]),
            ),
        )


def export_mcap(root: Path, out: Path, info: dict) -> dict:
    from mcap.writer import Writer

    ds = Dataset(root, info)
    m = _Msgs()
    T = m.T
    counts: dict[str, int] = {}
    with open(out, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="aptk")
        chans: dict[str, int] = {}

        def chan(key: str) -> int:
            if key not in chans:
                topic, typ = TOPICS[key]
                text = m.ts.generate_msgdef(typ, ros_version=2)[0]
                sid = w.register_schema(name=typ, encoding="ros2msg", data=text.encode())
                chans[key] = w.register_channel(topic=topic, message_encoding="cdr", schema_id=sid)
            return chans[key]

        def put(key: str, msg, stamp: int) -> None:
            data = m.ts.serialize_cdr(msg, TOPICS[key][1])
            w.add_message(channel_id=chan(key), log_time=stamp, publish_time=stamp, data=bytes(data))
            counts[TOPICS[key][0]] = counts.get(TOPICS[key][0], 0) + 1

        cols = ["width", "height", "encoding", "format", "step", "depth_scale", "data", "frame_id"]
        rgb = RowReader(root / stream_path("rgb"), cols) if ds.has_stream("rgb") else None
        depth = RowReader(root / stream_path("depth"), cols) if ds.has_stream("depth") else None
        scans = RowReader(root / stream_path("scan")) if ds.has_stream("scan") else None
        intr = ds.intrinsics
        events = [(s, "instruction", text) for s, text in ds.instructions()]
        ev = sorted(events)
        ei = 0
        for fr in ds.frame_rows():
            st = int(fr["stamp_ns"])
            while ei < len(ev) and ev[ei][0] <= st:
                put("instruction", T["std_msgs/msg/String"](data=ev[ei][2]), max(ev[ei][0], 0))
                ei += 1
            cam = fr["camera_frame"]
            if rgb is not None:
                r = rgb.row(fr["rgb_row"])
                if r["format"] in ("png", "jpeg"):
                    put("color_compressed", T["sensor_msgs/msg/CompressedImage"](
                        header=m.header(st, cam), format=r["format"], data=np.frombuffer(r["data"], np.uint8)), st)
                else:
                    put("color_raw", T["sensor_msgs/msg/Image"](
                        header=m.header(st, cam), height=r["height"], width=r["width"], encoding=r["encoding"],
                        is_bigendian=0, step=r["step"], data=np.frombuffer(r["data"], np.uint8)), st)
            if depth is not None and fr["depth_row"] >= 0:
                d = depth.row(fr["depth_row"])
                mm = np.clip(np.rint(decode_depth(d) * 1000.0), 0, 65535).astype("<u2")
                h, wd = mm.shape
                put("depth", T["sensor_msgs/msg/Image"](
                    header=m.header(st, cam), height=h, width=wd, encoding="16UC1", is_bigendian=0, step=2 * wd,
                    data=np.frombuffer(mm.tobytes(), np.uint8)), st)
            k = np.array([intr.fx, 0, intr.cx, 0, intr.fy, intr.cy, 0, 0, 1], np.float64)
            p = np.array([intr.fx, 0, intr.cx, 0, 0, intr.fy, intr.cy, 0, 0, 0, 1, 0], np.float64)
            put("camera_info", T["sensor_msgs/msg/CameraInfo"](
                header=m.header(st, cam), height=intr.height, width=intr.width, distortion_model="plumb_bob",
                d=np.zeros(5), k=k, r=np.eye(3).ravel(), p=p, binning_x=0, binning_y=0,
                roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)), st)
            tfs = [m.tf(st, fr["pose_frame"], cam, fr["camera_pose"])]
            if fr["base_pose"] is not None:
                tfs.append(m.tf(st, fr["pose_frame"], "base_link", fr["base_pose"]))
            put("tf", T["tf2_msgs/msg/TFMessage"](transforms=tfs), st)
            if fr["odom_pose"] is not None:
                o = fr["odom_pose"]
                pose = T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](x=o[0], y=o[1], z=o[2]),
                    orientation=T["geometry_msgs/msg/Quaternion"](x=o[3], y=o[4], z=o[5], w=o[6]))
                vec = T["geometry_msgs/msg/Vector3"]
                put("odometry", T["nav_msgs/msg/Odometry"](
                    header=m.header(st, "odom"), child_frame_id="base_link",
                    pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                    twist=T["geometry_msgs/msg/TwistWithCovariance"](
                        twist=T["geometry_msgs/msg/Twist"](linear=vec(x=0.0, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)),
                        covariance=np.zeros(36))), st)
            if scans is not None and fr["scan_row"] >= 0:
                s = scans.row(fr["scan_row"])
                put("scan", T["sensor_msgs/msg/LaserScan"](
                    header=m.header(st, s["frame_id"]), angle_min=s["angle_min"], angle_max=s["angle_max"],
                    angle_increment=s["angle_increment"], time_increment=s["time_increment"], scan_time=s["scan_time"],
                    range_min=s["range_min"], range_max=s["range_max"], ranges=np.asarray(s["ranges"], np.float32),
                    intensities=np.asarray(s["intensities"] or [], np.float32)), st)
        while ei < len(ev):
            put("instruction", T["std_msgs/msg/String"](data=ev[ei][2]), max(ev[ei][0], 0))
            ei += 1
        w.finish()
    return {"path": out.name, "profile": "ros2", "schemas": "ros2msg", "topics": counts, "bytes": out.stat().st_size}
