"""Turn deserialized ROS messages into dataset rows; encode images (run in worker threads).

Images are checked before anything else: an Image whose data length does not match
height x step (or whose step is shorter than width x bytes per pixel) is malformed and skipped.
"""

from __future__ import annotations

import json
import math
import struct
from typing import Any

import cv2
import numpy as np

# ROS image encodings this reader understands: bytes per pixel, channels.
ENCODINGS = {
    "rgb8": (3, 3),
    "bgr8": (3, 3),
    "rgba8": (4, 4),
    "bgra8": (4, 4),
    "mono8": (1, 1),
    "8UC1": (1, 1),
    "8UC3": (3, 3),
    "mono16": (2, 1),
    "16UC1": (2, 1),
    "32FC1": (4, 1),
}
DEPTH_ENCODINGS = {"16UC1", "mono16", "32FC1"}
CODECS = ("png", "jpeg", "raw")
JPEG_QUALITY = 95


class Malformed(Exception):
    """A message that cannot be used; ``reason`` is the counter it is counted under."""

    def __init__(self, reason: str, detail: str = "") -> None:
        super().__init__(reason, detail)
        self.reason, self.detail = reason, detail


def stamp_ns(header: Any) -> int:
    st = header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def frame_id(header: Any) -> str:
    return str(header.frame_id).lstrip("/")


def _pose7(p) -> list[float]:
    return [p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]


# -- images ------------------------------------------------------------------------------------
def image_job(msg: Any, role: str) -> dict:
    """Check a sensor_msgs/Image and return what the encoder needs (no copy of the pixels)."""
    enc = str(msg.encoding)
    if enc not in ENCODINGS:
        raise Malformed("unsupported_encoding", enc)
    bpp, ch = ENCODINGS[enc]
    w, h, step = int(msg.width), int(msg.height), int(msg.step)
    data = msg.data
    if w <= 0 or h <= 0 or step < w * bpp or len(data) != step * h:
        raise Malformed("bad_size", f"{w}x{h} {enc} step {step} with {len(data)} bytes")
    if role == "depth" and enc not in DEPTH_ENCODINGS:
        raise Malformed("unsupported_encoding", f"{enc} on the depth topic")
    return {"width": w, "height": h, "encoding": enc, "step": step, "bpp": bpp, "ch": ch,
            "bigendian": bool(msg.is_bigendian), "data": data}


def _pixels(job: dict) -> np.ndarray:
    enc, w, h, step, bpp = job["encoding"], job["width"], job["height"], job["step"], job["bpp"]
    buf = np.frombuffer(job["data"], dtype=np.uint8).reshape(h, step)[:, : w * bpp]
    if enc == "32FC1":
        dt = np.dtype(">f4" if job["bigendian"] else "<f4")
        return buf.copy().view(dt).reshape(h, w).astype(np.float32)
    if bpp == 2:
        dt = np.dtype(">u2" if job["bigendian"] else "<u2")
        return buf.copy().view(dt).reshape(h, w).astype(np.uint16)
    return buf.reshape(h, w, job["ch"]) if job["ch"] > 1 else buf.reshape(h, w)


def encode_image(job: dict, role: str, codec: str) -> tuple[str, Any, int, float]:
    """(format, data, step, depth_scale) for a checked Image; runs in a worker thread (cv2 frees the GIL).

    ``data`` is a bytes-like object (bytes, a uint8 array or a view of the read buffer), not copied
    into ``bytes``: the table writer hands its buffer to Parquet as it is.
    """
    enc = job["encoding"]
    scale = 0.0
    if role == "depth":
        scale = 1.0 if enc == "32FC1" else 0.001
    if codec == "raw":  # the bytes as they are; copied unless the read buffer they view is small
        return "raw", (bytes(job["data"]) if job.get("copy", True) else job["data"]), job["step"], scale
    px = _pixels(job)
    if role == "depth":
        if enc == "32FC1":  # metres -> millimetres, the RealSense convention; no return stays 0
            m = np.nan_to_num(px, nan=0.0, posinf=0.0, neginf=0.0)
            px = np.clip(np.rint(m * 1000.0), 0, 65535).astype(np.uint16)
            scale = 0.001
        ok, out = cv2.imencode(".png", px)  # depth is never lossy: PNG even when the colour codec is JPEG
        return "png", out.reshape(-1), 0, scale
    if enc == "rgb8":
        px = cv2.cvtColor(px, cv2.COLOR_RGB2BGR)
    elif enc == "rgba8":
        px = cv2.cvtColor(px, cv2.COLOR_RGBA2BGR)
    elif enc == "bgra8":
        px = cv2.cvtColor(px, cv2.COLOR_BGRA2BGR)
    if codec == "jpeg":
        ok, out = cv2.imencode(".jpg", px, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        return "jpeg", out.reshape(-1), 0, scale
    ok, out = cv2.imencode(".png", px)
    return "png", out.reshape(-1), 0, scale


def _png_size(b: bytes) -> tuple[int, int]:
    if len(b) >= 24 and b[:8] == b"\x89PNG\r\n\x1a\n":
        w, h = struct.unpack(">II", b[16:24])
        return int(w), int(h)
    return 0, 0


def _jpeg_size(b: bytes) -> tuple[int, int]:
    i, n = 2, len(b)
    while i + 9 < n:
        if b[i] != 0xFF:
            i += 1
            continue
        marker = b[i + 1]
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:
            i += 2
            continue
        (ln,) = struct.unpack(">H", b[i + 2 : i + 4])
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            h, w = struct.unpack(">HH", b[i + 5 : i + 9])
            return int(w), int(h)
        i += 2 + ln
    return 0, 0


def compressed_row(msg: Any, role: str) -> dict:
    """A CompressedImage passes through as it is (no re-encoding); only a compressedDepth header is cut."""
    fmt = str(msg.format)
    data = bytes(msg.data)
    scale = 0.001 if role == "depth" else 0.0
    if "compresseddepth" in fmt.lower() and len(data) > 12 and data[12:20] == b"\x89PNG\r\n\x1a\n":
        data = data[12:]  # image_transport's compressedDepth: 12-byte header (format, quantization), then PNG
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        kind = "png"
        w, h = _png_size(data)
    elif data[:2] == b"\xff\xd8":
        kind = "jpeg"
        w, h = _jpeg_size(data)
    else:
        raise Malformed("unsupported_compression", fmt)
    return {"width": w, "height": h, "encoding": fmt, "format": kind, "step": 0, "depth_scale": scale, "data": data}


# -- other messages ----------------------------------------------------------------------------
def odometry_row(msg: Any) -> dict:
    t = msg.twist.twist
    return {
        "child_frame_id": str(msg.child_frame_id).lstrip("/"),
        "pose": _pose7(msg.pose.pose),
        "twist": [t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z],
    }


def tf_rows(msg: Any, is_static: bool) -> list[dict]:
    rows = []
    for ts in msg.transforms:
        tr, q = ts.transform.translation, ts.transform.rotation
        pose = [tr.x, tr.y, tr.z, q.x, q.y, q.z, q.w]
        if not all(math.isfinite(v) for v in pose) or (q.x == q.y == q.z == q.w == 0):
            raise Malformed("bad_transform", f"{ts.header.frame_id} -> {ts.child_frame_id}")
        rows.append({
            "header_stamp_ns": stamp_ns(ts.header),
            "frame_id": frame_id(ts.header),
            "child_frame_id": str(ts.child_frame_id).lstrip("/"),
            "transform": pose,
            "is_static": is_static,
        })
    return rows


def scan_row(msg: Any) -> dict:
    return {
        "angle_min": float(msg.angle_min),
        "angle_max": float(msg.angle_max),
        "angle_increment": float(msg.angle_increment),
        "time_increment": float(msg.time_increment),
        "scan_time": float(msg.scan_time),
        "range_min": float(msg.range_min),
        "range_max": float(msg.range_max),
        # copies: the deserialized arrays are views that would pin the whole read chunk in memory
        "ranges": np.array(msg.ranges, dtype=np.float32, copy=True),
        "intensities": np.array(msg.intensities, dtype=np.float32, copy=True),
    }


def camera_info_row(msg: Any) -> dict:
    k = [float(v) for v in msg.k] if hasattr(msg, "k") else [float(v) for v in msg.K]
    p = [float(v) for v in msg.p] if hasattr(msg, "p") else [float(v) for v in msg.P]
    d = [float(v) for v in msg.d] if hasattr(msg, "d") else [float(v) for v in msg.D]
    if len(k) != 9 or len(p) != 12:
        raise Malformed("bad_camera_info", f"K has {len(k)} values, P has {len(p)}")
    return {"width": int(msg.width), "height": int(msg.height), "distortion_model": str(msg.distortion_model),
            "d": d, "k": k, "p": p}


def ground_truth_stamp(text: str) -> int | None:
    try:
        d = json.loads(text)
    except ValueError:
        raise Malformed("bad_json", text[:60]) from None
    if not isinstance(d, dict):
        raise Malformed("bad_json", "not an object")
    st = d.get("stamp_ns")
    return int(st) if isinstance(st, int) else None
