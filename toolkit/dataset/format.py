"""The aptk dataset format (see docs/dataset.md): layout, version and the Arrow schema of each table.

A dataset is a directory::

    meta/info.json      format version, sources (size, sha256), profile, topics, clocks, sync, intrinsics, stats
    meta/world.json     the simulator's /sim/world message, when the log has one
    data/<stream>.parquet   one table per stream (rgb, depth, camera_info, odometry, tf, scan, instructions, ground_truth)
    frames.parquet      the synchronized perception-frame index, one row per kept RGB frame
    dataset.mcap        (optional, --mcap) the synchronized stream for Foxglove / Rerun
"""

from __future__ import annotations

import pyarrow as pa

FORMAT_NAME = "aptk-dataset"
FORMAT_VERSION = "1.0"
# Readers accept any 1.x: minor versions only add columns or info keys.
SUPPORTED_MAJOR = 1

INFO_PATH = "meta/info.json"
WORLD_PATH = "meta/world.json"
FRAMES_PATH = "frames.parquet"
MCAP_PATH = "dataset.mcap"

POSE7 = pa.list_(pa.float64(), 7)  # x, y, z, qx, qy, qz, qw

_COMMON = [
    pa.field("log_time_ns", pa.int64(), nullable=False),
    pa.field("header_stamp_ns", pa.int64(), nullable=False),
    pa.field("frame_id", pa.string(), nullable=False),
]

IMAGE_SCHEMA = pa.schema(
    _COMMON
    + [
        pa.field("width", pa.int32()),
        pa.field("height", pa.int32()),
        pa.field("encoding", pa.string()),  # the ROS encoding (rgb8, 16UC1, ...) or CompressedImage format string
        pa.field("format", pa.string()),  # how ``data`` is stored: png, jpeg or raw
        pa.field("step", pa.int32()),  # row stride of raw data in bytes (0 for png/jpeg)
        pa.field("depth_scale", pa.float64()),  # metres per unit of a depth image (0.001 for 16UC1 mm); 0 for colour
        pa.field("data", pa.binary()),
    ]
)

STREAM_SCHEMAS: dict[str, pa.Schema] = {
    "rgb": IMAGE_SCHEMA,
    "depth": IMAGE_SCHEMA,
    "camera_info": pa.schema(
        _COMMON
        + [
            pa.field("width", pa.int32()),
            pa.field("height", pa.int32()),
            pa.field("distortion_model", pa.string()),
            pa.field("d", pa.list_(pa.float64())),
            pa.field("k", pa.list_(pa.float64(), 9)),
            pa.field("p", pa.list_(pa.float64(), 12)),
        ]
    ),
    "odometry": pa.schema(
        _COMMON
        + [
            pa.field("child_frame_id", pa.string()),
            pa.field("pose", POSE7),
            pa.field("twist", pa.list_(pa.float64(), 6)),  # vx, vy, vz, wx, wy, wz in child frame
        ]
    ),
    "tf": pa.schema(
        _COMMON  # frame_id is the parent frame
        + [
            pa.field("child_frame_id", pa.string()),
            pa.field("transform", POSE7),  # parent <- child
            pa.field("is_static", pa.bool_()),
        ]
    ),
    "scan": pa.schema(
        _COMMON
        + [
            pa.field("angle_min", pa.float32()),
            pa.field("angle_max", pa.float32()),
            pa.field("angle_increment", pa.float32()),
            pa.field("time_increment", pa.float32()),
            pa.field("scan_time", pa.float32()),
            pa.field("range_min", pa.float32()),
            pa.field("range_max", pa.float32()),
            pa.field("ranges", pa.list_(pa.float32())),
            pa.field("intensities", pa.list_(pa.float32())),
        ]
    ),
    "instructions": pa.schema(_COMMON + [pa.field("text", pa.string())]),
    "ground_truth": pa.schema(_COMMON + [pa.field("json", pa.string())]),
}

FRAMES_SCHEMA = pa.schema(
    [
        pa.field("frame_index", pa.int64(), nullable=False),
        pa.field("stamp_ns", pa.int64(), nullable=False),  # RGB header stamp (the sync clock)
        pa.field("log_time_ns", pa.int64(), nullable=False),  # RGB log (receive) time
        pa.field("rgb_row", pa.int64(), nullable=False),  # row in data/rgb.parquet
        pa.field("depth_row", pa.int64(), nullable=False),  # row in data/depth.parquet, -1 when the log has no depth
        pa.field("depth_skew_ns", pa.int64(), nullable=False),
        pa.field("pose_frame", pa.string(), nullable=False),  # root of camera_pose/base_pose: map, else odom
        pa.field("camera_frame", pa.string(), nullable=False),
        pa.field("camera_pose", POSE7, nullable=False),  # pose_frame <- camera optical, TF tree at stamp_ns
        pa.field("base_pose", POSE7),  # pose_frame <- base_link
        pa.field("tf_skew_ns", pa.int64(), nullable=False),  # largest gap to a TF sample along the chain
        pa.field("odom_pose", POSE7),  # odom <- base_link from the odometry topic, interpolated
        pa.field("odom_skew_ns", pa.int64()),
        pa.field("scan_row", pa.int64(), nullable=False),  # nearest scan within tolerance, else -1
        pa.field("scan_skew_ns", pa.int64()),
        pa.field("ground_truth_row", pa.int64(), nullable=False),  # -1 when none
    ]
)

STREAMS = tuple(STREAM_SCHEMAS)
# The role of the topic profile that feeds each stream.
STREAM_ROLE = {
    "rgb": "rgb",
    "depth": "depth",
    "camera_info": "camera_info",
    "odometry": "odometry",
    "tf": "tf",  # tf and tf_static both go into the tf table (is_static tells them apart)
    "scan": "scan",
    "instructions": "instruction",
    "ground_truth": "ground_truth",
}


def stream_path(stream: str) -> str:
    return f"data/{stream}.parquet"
