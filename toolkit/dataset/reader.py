"""The lazy dataset reader: ``Dataset.open(path)``; frames decode their images on first access."""

from __future__ import annotations

import bisect
import json
import math
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pyarrow.parquet as pq

from ..errors import DatasetError
from ..messages import CameraIntrinsics, Frame, LaserScan
from ..transforms import Transform
from .format import FORMAT_NAME, FRAMES_PATH, FRAMES_SCHEMA, INFO_PATH, SUPPORTED_MAJOR, WORLD_PATH, stream_path
from .info import info_problems

# Without camera_info, a RealSense D435 colour camera's horizontal field of view (documented fallback).
DEFAULT_HFOV_DEG = 69.4


def open_parquet(path: Path) -> pq.ParquetFile:
    try:
        return pq.ParquetFile(path)
    except Exception as e:  # noqa: BLE001 - arrow raises several types for broken files
        raise DatasetError(f"{path}: not a readable Parquet file ({e}); the dataset is damaged, re-ingest the log") from None


def read_parquet(path: Path, columns: list[str] | None = None):
    try:
        return pq.read_table(path, columns=columns)
    except Exception as e:  # noqa: BLE001
        raise DatasetError(f"{path}: not a readable Parquet file ({e}); the dataset is damaged, re-ingest the log") from None


class RowReader:
    """Random access to rows of one Parquet table, one decoded row group cached (sequential reads are cheap)."""

    def __init__(self, path: Path, columns: list[str] | None = None) -> None:
        self.path = path
        self.file = open_parquet(path)
        self.columns = columns
        md = self.file.metadata
        self.starts = [0]
        for i in range(md.num_row_groups):
            self.starts.append(self.starts[-1] + md.row_group(i).num_rows)
        self.num_rows = self.starts[-1]
        self._group = -1
        self._cols: dict[str, list] = {}

    def row(self, i: int) -> dict[str, Any]:
        if not 0 <= i < self.num_rows:
            raise DatasetError(f"{self.path}: row {i} out of range (the table has {self.num_rows} rows)")
        g = bisect.bisect_right(self.starts, i) - 1
        if g != self._group:
            try:
                t = self.file.read_row_group(g, columns=self.columns)
            except Exception as e:  # noqa: BLE001 - arrow raises several types for damaged pages
                raise DatasetError(f"{self.path}: row group {g} (rows {self.starts[g]}..{self.starts[g + 1] - 1}) "
                                   f"cannot be read: {e}; the dataset is damaged, re-ingest the log") from None
            self._cols = {name: t.column(name) for name in t.column_names}
            self._group = g
        j = i - self.starts[g]
        return {k: v[j].as_py() for k, v in self._cols.items()}


def decode_color(rec: dict[str, Any]) -> np.ndarray:
    import cv2

    fmt, data = rec["format"], rec["data"]
    if fmt == "raw":
        enc, w, h, step = rec["encoding"], rec["width"], rec["height"], rec["step"]
        ch = {"rgb8": 3, "bgr8": 3, "8UC3": 3, "rgba8": 4, "bgra8": 4, "mono8": 1, "8UC1": 1}.get(enc)
        if ch is None:
            raise DatasetError(f"raw colour image with encoding {enc!r} cannot be decoded")
        px = np.frombuffer(data, np.uint8).reshape(h, step)[:, : w * ch].reshape(h, w, ch)
        if enc in ("bgr8", "8UC3"):
            return np.ascontiguousarray(px[..., ::-1])
        if enc == "rgba8":
            return np.ascontiguousarray(px[..., :3])
        if enc == "bgra8":
            return np.ascontiguousarray(px[..., 2::-1])
        if ch == 1:
            return np.repeat(px, 3, axis=2)
        return px.copy()
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise DatasetError(f"a {fmt} colour image cannot be decoded")
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGB)
    else:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    if img.dtype != np.uint8:
        img = (img >> 8).astype(np.uint8)
    return img


def decode_depth(rec: dict[str, Any]) -> np.ndarray:
    """Depth in metres (float32), 0 where there is no return."""
    import cv2

    fmt, data, scale = rec["format"], rec["data"], rec["depth_scale"] or 0.001
    if fmt == "raw":
        enc, w, h, step = rec["encoding"], rec["width"], rec["height"], rec["step"]
        buf = np.frombuffer(data, np.uint8).reshape(h, step)
        if enc == "32FC1":
            d = buf[:, : w * 4].copy().view("<f4").reshape(h, w)
            return np.nan_to_num(d, nan=0.0, posinf=0.0, neginf=0.0).astype(np.float32)
        # one conversion and one in-place scaling (float32 times the scale as float32, as ``* scale`` does)
        d = buf[:, : w * 2].view("<u2").reshape(h, w).astype(np.float32)
        d *= scale
        return d
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise DatasetError(f"a {fmt} depth image cannot be decoded")
    if img.ndim == 3:
        img = img[..., 0]
    return (img.astype(np.float32) * np.float32(scale)).astype(np.float32)


class Dataset:
    """A dataset directory written by ``aptk ingest``. ``len(ds)`` is the number of frames."""

    def __init__(self, path: Path, info: dict) -> None:
        self.path = path
        self.info = info
        self._frames = read_parquet(path / FRAMES_PATH)
        missing = [f.name for f in FRAMES_SCHEMA if f.name not in self._frames.column_names]
        if missing:
            raise DatasetError(f"{path / FRAMES_PATH}: columns {missing} are missing; re-ingest the log")
        self._intrinsics = self._make_intrinsics()

    @staticmethod
    def open(path: str | Path) -> "Dataset":
        path = Path(path)
        info_path = path / INFO_PATH
        if not info_path.is_file():
            if not path.exists():
                raise DatasetError(f"{path}: no such dataset (the directory does not exist)")
            raise DatasetError(f"{path}: not an aptk dataset ({INFO_PATH} is missing); make one with `aptk ingest`")
        try:
            info = json.loads(info_path.read_text(encoding="utf-8"))
        except ValueError as e:
            raise DatasetError(f"{info_path}: not valid JSON: {e}") from None
        if isinstance(info, dict) and info.get("format") not in (None, FORMAT_NAME):
            raise DatasetError(f"{info_path}: format is {info.get('format')!r}, expected {FORMAT_NAME!r}")
        problems = info_problems(info)
        if problems:
            more = f" (and {len(problems) - 1} more; `aptk dataset validate` lists them)" if len(problems) > 1 else ""
            raise DatasetError(f"{info_path}: {problems[0]}{more}")
        if info.get("format") != FORMAT_NAME:
            raise DatasetError(f"{info_path}: format is {info.get('format')!r}, expected {FORMAT_NAME!r}")
        ver = str(info.get("format_version", ""))
        try:
            major = int(ver.split(".")[0])
        except ValueError:
            major = -1
        if major != SUPPORTED_MAJOR:
            raise DatasetError(
                f"{info_path}: format version {ver!r} is not supported (this aptk reads {SUPPORTED_MAJOR}.x); re-ingest the log"
            )
        if not (path / FRAMES_PATH).is_file():
            raise DatasetError(f"{path}: {FRAMES_PATH} is missing; the dataset is incomplete, re-ingest the log")
        return Dataset(path, info)

    # -- basic facts ---------------------------------------------------------------------------
    def __len__(self) -> int:
        return self._frames.num_rows

    @property
    def duration_ns(self) -> int:
        return int(self.info.get("end_ns", 0)) - int(self.info.get("start_ns", 0))

    def has_stream(self, stream: str) -> bool:
        return (self.path / stream_path(stream)).is_file()

    def table(self, stream: str, columns: list[str] | None = None):
        """A whole stream as a pyarrow Table (use ``columns`` to leave the images out)."""
        p = self.path / stream_path(stream)
        if not p.is_file():
            raise DatasetError(f"{self.path}: the dataset has no {stream} stream")
        return read_parquet(p, columns)

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics

    def _make_intrinsics(self) -> CameraIntrinsics:
        cam = (self.info.get("camera") or {}).get("intrinsics")
        if cam:
            return CameraIntrinsics(int(cam["width"]), int(cam["height"]), float(cam["fx"]), float(cam["fy"]),
                                    float(cam["cx"]), float(cam["cy"]))
        w = int((self.info.get("camera") or {}).get("width") or 640)
        h = int((self.info.get("camera") or {}).get("height") or 480)
        f = (w / 2) / math.tan(math.radians(DEFAULT_HFOV_DEG) / 2)
        return CameraIntrinsics(w, h, f, f, (w - 1) / 2, (h - 1) / 2)

    # -- content -------------------------------------------------------------------------------
    def instructions(self) -> list[tuple[int, str]]:
        if not self.has_stream("instructions"):
            return []
        t = self.table("instructions", ["header_stamp_ns", "text"])
        return [(int(s), str(x)) for s, x in zip(t.column("header_stamp_ns").to_pylist(), t.column("text").to_pylist())]

    def world(self):
        p = self.path / WORLD_PATH
        if not p.is_file():
            return None
        from ..sim.world import parse_world_text

        try:
            d = json.loads(p.read_text(encoding="utf-8"))
        except ValueError as e:
            raise DatasetError(f"{p}: not valid JSON: {e}") from None
        spec = d.get("spec", d) if isinstance(d, dict) else d
        return parse_world_text(json.dumps(spec), f"{p} (from /sim/world)")

    def frame_rows(self) -> Iterator[dict[str, Any]]:
        """The rows of frames.parquet as dicts, in order."""
        for batch in self._frames.to_batches(max_chunksize=1024):
            yield from batch.to_pylist()

    def frames(self, start: int = 0, stop: int | None = None) -> Iterator[Frame]:
        """Synchronized frames; rgb/depth are decoded when first accessed."""
        img_cols = ["width", "height", "encoding", "format", "step", "depth_scale", "data"]
        self._check_streams()
        rgb = RowReader(self.path / stream_path("rgb"), img_cols) if self.has_stream("rgb") else None
        depth = RowReader(self.path / stream_path("depth"), img_cols) if self.has_stream("depth") else None
        scans = RowReader(self.path / stream_path("scan")) if self.has_stream("scan") else None
        gts = RowReader(self.path / stream_path("ground_truth"), ["json"]) if self.has_stream("ground_truth") else None
        sensor_pose = self._laser_pose()
        intr = self._intrinsics
        for k, fr in enumerate(self.frame_rows()):
            if k < start:
                continue
            if stop is not None and k >= stop:
                break
            rrec = rgb.row(fr["rgb_row"]) if rgb else None
            drec = depth.row(fr["depth_row"]) if depth and fr["depth_row"] >= 0 else None
            scan = None
            if scans is not None and fr["scan_row"] >= 0:
                s = scans.row(fr["scan_row"])
                scan = LaserScan(int(s["header_stamp_ns"]), float(s["angle_min"]), float(s["angle_increment"]),
                                 float(s["range_min"]), float(s["range_max"]),
                                 np.asarray(s["ranges"], dtype=np.float32), sensor_pose.get(s["frame_id"], Transform()))
            gt = json.loads(gts.row(fr["ground_truth_row"])["json"]) if gts is not None and fr["ground_truth_row"] >= 0 else None
            base = fr["base_pose"] if fr["base_pose"] is not None else fr["camera_pose"]
            yield Frame(
                stamp_ns=int(fr["stamp_ns"]),
                intrinsics=intr,
                camera_pose=Transform.from_pose7(fr["camera_pose"]),
                base_pose=Transform.from_pose7(base),
                rgb_source=_named(decode_color, rrec, k, fr["rgb_row"], rgb.path),
                depth_source=(_named(decode_depth, drec, k, fr["depth_row"], depth.path) if drec
                              else (lambda: np.zeros((intr.height, intr.width), np.float32))),
                scan=scan,
                ground_truth=gt,
                index=int(fr["frame_index"]),
                odom_pose=Transform.from_pose7(fr["odom_pose"]) if fr["odom_pose"] is not None else None,
            )

    def _check_streams(self) -> None:
        """A frame index that points into a stream whose file is gone is an error, not black images."""
        if not len(self):
            return
        if not self.has_stream("rgb"):
            raise DatasetError(f"{self.path}: {stream_path('rgb')} is missing but frames.parquet indexes "
                               f"{len(self)} RGB frames; the dataset is incomplete, re-ingest the log")
        if not self.has_stream("depth") and (self._frames.column("depth_row").to_numpy() >= 0).any():
            raise DatasetError(f"{self.path}: {stream_path('depth')} is missing but frames.parquet points into it; "
                               f"the dataset is incomplete, re-ingest the log")

    def _laser_pose(self) -> dict[str, Transform]:
        """base_link <- laser from the static TF, per laser frame id."""
        cam = self.info.get("static_tf") or {}
        out = {}
        for frame, pose in (cam.get("base_link") or {}).items():
            out[frame] = Transform.from_pose7(pose)
        return out


def _named(decode, rec: dict[str, Any], frame: int, row: int, path: Path):
    """A lazy decoder whose error names the frame, the row and the file."""

    def run():
        try:
            return decode(rec)
        except DatasetError as e:
            raise DatasetError(f"frame {frame}: {path} row {row}: {e}") from None
        except ValueError as e:  # raw data of the wrong length for its width, height and step
            raise DatasetError(f"frame {frame}: {path} row {row}: the image cannot be decoded: {e}") from None

    return run
