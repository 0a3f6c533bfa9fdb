"""The shape of meta/info.json, checked before anything reads it (a hand-edited or damaged file gives
one message naming the key, not a traceback deep in a reader)."""

from __future__ import annotations

from typing import Any

_INT = "an integer"
_NUM = "a number"
_STR = "a string"
_DICT = "a mapping"
_LIST = "a list"


def _is(v: Any, kind: str, nullable: bool = False) -> bool:
    if v is None:
        return nullable
    if kind == _INT:
        return isinstance(v, int) and not isinstance(v, bool)
    if kind == _NUM:
        return isinstance(v, (int, float)) and not isinstance(v, bool)
    return isinstance(v, {_STR: str, _DICT: dict, _LIST: list}[kind])


# key -> (kind, nullable, required)
_TOP = {
    "format": (_STR, False, True), "format_version": (_STR, False, True), "sources": (_LIST, False, False),
    "profile": (_DICT, False, False), "topics": (_DICT, False, False), "sync": (_DICT, False, False),
    "streams": (_DICT, False, False), "start_ns": (_INT, True, False), "end_ns": (_INT, True, False),
    "camera": (_DICT, True, False), "static_tf": (_DICT, True, False), "clocks": (_DICT, False, False),
    "salvage": (_DICT, False, False), "image_codec": (_STR, True, False),
}
_SOURCE = {"file": (_STR, False, True), "size": (_INT, False, True), "sha256": (_STR, False, True)}
_STREAM = {"rows": (_INT, False, True), "file_bytes": (_INT, False, False), "rate_hz": (_NUM, True, False),
           "skipped": (_DICT, False, False)}
_TOPIC = {"type": (_STR, False, True), "count": (_INT, True, False)}
_SYNC = {"frames": (_INT, False, False), "rgb_messages": (_INT, False, False), "dropped": (_DICT, False, False),
         "skew": (_DICT, True, False), "policy": (_DICT, False, False), "notes": (_LIST, False, False)}
_INTRINSICS = {"width": (_INT, False, True), "height": (_INT, False, True), "fx": (_NUM, False, True),
               "fy": (_NUM, False, True), "cx": (_NUM, False, True), "cy": (_NUM, False, True)}
_CAMERA = {"width": (_INT, True, False), "height": (_INT, True, False), "intrinsics": (_DICT, True, False)}
_PROFILE = {"name": (_STR, False, False), "roles": (_DICT, False, False)}
_SALVAGE = {"damage": (_LIST, False, False), "lost_bytes": (_INT, False, False)}
_CLOCKS = {"notes": (_LIST, False, False)}


def _check(d: dict, spec: dict, where: str, out: list[str]) -> None:
    for key, (kind, nullable, required) in spec.items():
        if key not in d:
            if required:
                out.append(f"{where}{key} is missing")
            continue
        if not _is(d[key], kind, nullable):
            out.append(f"{where}{key} should be {kind}{' or null' if nullable else ''}, got {type(d[key]).__name__} {str(d[key])[:40]!r}")


def info_problems(info: Any) -> list[str]:
    """Every key of info.json a reader relies on that is missing or of the wrong type."""
    if not isinstance(info, dict):
        return [f"the top level should be a mapping, got {type(info).__name__}"]
    out: list[str] = []
    _check(info, _TOP, "", out)
    if out:
        return out
    for i, s in enumerate(info.get("sources", [])):
        if not isinstance(s, dict):
            out.append(f"sources[{i}] should be a mapping")
        else:
            _check(s, _SOURCE, f"sources[{i}].", out)
    for group, spec in (("streams", _STREAM), ("topics", _TOPIC)):
        for name, s in info.get(group, {}).items():
            if not isinstance(s, dict):
                out.append(f"{group}.{name} should be a mapping")
            else:
                _check(s, spec, f"{group}.{name}.", out)
    _check(info.get("sync", {}), _SYNC, "sync.", out)
    _check(info.get("profile", {}), _PROFILE, "profile.", out)
    _check(info.get("salvage", {}), _SALVAGE, "salvage.", out)
    _check(info.get("clocks", {}), _CLOCKS, "clocks.", out)
    cam = info.get("camera") or {}
    _check(cam, _CAMERA, "camera.", out)
    if isinstance(cam.get("intrinsics"), dict):
        _check(cam["intrinsics"], _INTRINSICS, "camera.intrinsics.", out)
    for k, v in ((info.get("sync") or {}).get("skew") or {}).items():
        if v is not None and not (isinstance(v, dict) and all(x in v and _is(v[x], _INT, True) for x in ("mean_ns", "p50_ns", "max_ns"))):
            out.append(f"sync.skew.{k} should be a mapping of mean_ns, p50_ns, max_ns integers")
    pol = (info.get("sync") or {}).get("policy") or {}
    for k in ("max_depth_skew_ns", "max_pose_skew_ns", "max_scan_skew_ns"):
        if k in pol and not _is(pol[k], _INT):
            out.append(f"sync.policy.{k} should be an integer")
    base_tf = (info.get("static_tf") or {}).get("base_link") or {}
    for frame, pose in base_tf.items() if isinstance(base_tf, dict) else [("base_link", None)]:
        if not (isinstance(pose, list) and len(pose) == 7 and all(_is(x, _NUM) for x in pose)):
            out.append(f"static_tf.base_link.{frame} should be 7 numbers (x, y, z, qx, qy, qz, qw)")
    return out
