"""Integrity of model files: the sha256 of each file is recorded in its metadata when it is written
and checked when it is loaded; weights must be finite.

A flipped byte in an ONNX detector or a ``.safetensors`` model still loads and gives wrong answers;
the checksum turns that into a clear refusal naming the file. See docs/reliability.md.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

from .errors import IntegrityError


def sha256_bytes(data: bytes | memoryview) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


def verify_bytes(data: bytes, expected: str | None, path: str | os.PathLike, *, retrain: str) -> None:
    """Raise IntegrityError when ``data`` (the content of ``path``) does not hash to ``expected``.
    ``expected`` None: the metadata predates checksums; nothing to compare."""
    if expected is None:
        return
    got = sha256_bytes(data)
    if got != expected:
        raise IntegrityError(
            f"{path}: the file is damaged or was changed: its sha256 is {got[:16]}..., its metadata "
            f"records {expected[:16]}...; {retrain}"
        )


def verify_file(path: str | os.PathLike, expected: str | None, *, retrain: str) -> None:
    if expected is None:
        return
    got = sha256_file(path)
    if got != expected:
        raise IntegrityError(
            f"{path}: the file is damaged or was changed: its sha256 is {got[:16]}..., its metadata "
            f"records {expected[:16]}...; {retrain}"
        )


def check_finite(values: np.ndarray, what: str) -> None:
    """Refuse NaN or infinite weights (a diverged training run or a damaged file)."""
    a = np.asarray(values)
    if a.dtype.kind in "fc" and not np.isfinite(a).all():
        bad = int((~np.isfinite(a)).sum())
        raise IntegrityError(f"{what}: {bad} of {a.size} weights are NaN or infinite; the model is unusable, retrain it")


def onnx_initializers_finite(data: bytes, path: str | os.PathLike) -> None:
    """Every float initializer (weight tensor) of an ONNX model is finite."""
    import onnx
    from onnx import numpy_helper

    try:
        model = onnx.load_from_string(data)
    except Exception as e:  # noqa: BLE001 - protobuf raises its own types for damaged files
        raise IntegrityError(f"{path}: not a readable ONNX model: {e}") from None
    for init in model.graph.initializer:
        if init.data_location == onnx.TensorProto.EXTERNAL:
            continue
        check_finite(numpy_helper.to_array(init), f"{path} ({init.name})")


def verified_onnx(path: str | os.PathLike) -> bytes:
    """The bytes of an ONNX model, checked against the sha256 its metadata (``NAME.json`` beside it,
    key ``sha256``) records, with finite weights. A model without such metadata (a user's own
    YOLOv8 file) is only checked for finite weights."""
    import json

    path = Path(path)
    data = path.read_bytes()
    meta_path = path.with_suffix(".json")
    expected = None
    if meta_path.is_file():
        try:
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
        except ValueError as e:
            raise IntegrityError(f"{meta_path}: the detector's metadata is not valid JSON: {e}") from None
        expected = meta.get("sha256") if isinstance(meta, dict) else None
    verify_bytes(data, expected, path, retrain="retrain it with `aptk perception train` or restore the file")
    onnx_initializers_finite(data, path)
    return data


def record_in(meta: dict, key: str, path: Path) -> dict:
    """``meta`` with ``key`` set to the sha256 of ``path`` (for writers and for re-stamping shipped files)."""
    meta[key] = sha256_file(path)
    return meta
