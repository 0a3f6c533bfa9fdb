"""Image checks and codecs for every supported encoding, and the reader's decoding of them."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from toolkit.dataset.reader import decode_color, decode_depth
from toolkit.ingest import convert


def _msg(px: np.ndarray, enc: str, *, data: bytes | None = None, step: int | None = None):
    h, w = px.shape[:2]
    raw = px.tobytes() if data is None else data
    return SimpleNamespace(encoding=enc, width=w, height=h, is_bigendian=0,
                           step=step if step is not None else len(px.tobytes()) // h, data=np.frombuffer(raw, np.uint8))


def _roundtrip(msg, role: str, codec: str):
    job = convert.image_job(msg, role)
    fmt, data, step, scale = convert.encode_image(job, role, codec)
    rec = {"format": fmt, "data": bytes(data), "encoding": job["encoding"], "width": job["width"],
           "height": job["height"], "step": step, "depth_scale": scale}
    return (decode_depth if role == "depth" else decode_color)(rec)


RGB = (np.arange(6 * 8 * 3) % 251).astype(np.uint8).reshape(6, 8, 3)


@pytest.mark.parametrize("codec", ["png", "raw"])
def test_colour_encodings_roundtrip(codec):
    assert np.array_equal(_roundtrip(_msg(RGB, "rgb8"), "rgb", codec), RGB)
    assert np.array_equal(_roundtrip(_msg(np.ascontiguousarray(RGB[..., ::-1]), "bgr8"), "rgb", codec), RGB)
    mono = RGB[..., 0].copy()
    out = _roundtrip(_msg(mono, "mono8"), "rgb", codec)
    assert out.shape == (6, 8, 3) and np.array_equal(out[..., 1], mono)


@pytest.mark.parametrize("codec", ["png", "raw"])
def test_depth_encodings_roundtrip(codec):
    mm = (np.arange(48, dtype=np.uint16) * 100).reshape(6, 8)
    assert np.allclose(_roundtrip(_msg(mm, "16UC1"), "depth", codec), mm / 1000.0, atol=1e-6)
    m = (mm / 1000.0).astype(np.float32)
    m[0, 1] = np.nan
    out = _roundtrip(_msg(m, "32FC1"), "depth", codec)
    assert out[0, 1] == 0.0 and out.dtype == np.float32
    assert np.allclose(out[1:], m[1:], atol=5e-4)  # png stores millimetres


def test_padded_rows_are_read_with_their_step():
    padded = np.zeros((6, 32), np.uint8)
    padded[:, :24] = RGB.reshape(6, 24)
    msg = _msg(RGB, "rgb8", data=padded.tobytes(), step=32)
    assert np.array_equal(_roundtrip(msg, "rgb", "png"), RGB)


@pytest.mark.parametrize("bad", [
    dict(data=b"\0" * 30),  # the rosbags-rs case: claims 8x6 rgb8, carries 30 bytes
    dict(step=10),  # step shorter than width x 3
])
def test_malformed_images_are_refused(bad):
    with pytest.raises(convert.Malformed) as e:
        convert.image_job(_msg(RGB, "rgb8", **bad), "rgb")
    assert e.value.reason == "bad_size"
    with pytest.raises(convert.Malformed, match="unsupported_encoding"):
        convert.image_job(_msg(RGB, "yuv422"), "rgb")
    with pytest.raises(convert.Malformed, match="unsupported_encoding"):
        convert.image_job(_msg(RGB, "rgb8"), "depth")


def test_compressed_passthrough_sizes():
    import cv2

    ok, png = cv2.imencode(".png", RGB)
    ok, jpg = cv2.imencode(".jpg", RGB)
    for data, kind in ((png.tobytes(), "png"), (jpg.tobytes(), "jpeg")):
        row = convert.compressed_row(SimpleNamespace(format=f"rgb8; {kind} compressed bgr8", data=np.frombuffer(data, np.uint8)), "rgb")
        assert row["format"] == kind and (row["width"], row["height"]) == (8, 6) and row["data"] == data
    depth = b"\0" * 12 + png.tobytes()  # image_transport compressedDepth header
    row = convert.compressed_row(SimpleNamespace(format="16UC1; compressedDepth png", data=np.frombuffer(depth, np.uint8)), "depth")
    assert row["format"] == "png" and row["data"] == png.tobytes()
    with pytest.raises(convert.Malformed):
        convert.compressed_row(SimpleNamespace(format="h264", data=np.zeros(20, np.uint8)), "rgb")
