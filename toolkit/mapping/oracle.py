"""Oracle detections from a rendered frame's ground truth, for mapping tests and benchmarks.

The renderer reports every visible object's box and pixel count; an oracle detector returns those
of the requested classes with enough pixels, so map tests measure the map, not the detectors.
"""

from __future__ import annotations

import math
from typing import Iterable

from ..messages import Detection


def oracle_detections(world, boxes: dict, pixels: dict, classes: Iterable[str], *, min_pixels: int = 40,
                      score: float = 0.95) -> list[Detection]:
    classes = set(classes)
    out = []
    for oid, box in boxes.items():
        o = world.by_id.get(oid)
        if o is None or o.class_name not in classes or pixels.get(oid, 0) < min_pixels:
            continue
        out.append(Detection(o.class_name, tuple(float(v) for v in box), score, f"oracle_{o.class_name}"))
    return out


def drive_route(start: tuple[float, float, float], route, step_m: float = 0.3, turn_rad: float = 0.6):
    """Poses (x, y, yaw) along ``route`` at most ``step_m`` and ``turn_rad`` apart (turn, then drive)."""
    x, y, yaw = start
    out = [(x, y, yaw)]
    for wx, wy in route:
        while math.hypot(wx - x, wy - y) > 1e-6:
            want = math.atan2(wy - y, wx - x)
            d_yaw = (want - yaw + math.pi) % (2 * math.pi) - math.pi
            if abs(d_yaw) > 1e-6:
                yaw += max(-turn_rad, min(turn_rad, d_yaw))
                if abs(d_yaw) > turn_rad:
                    out.append((x, y, yaw))
                    continue
            d = min(step_m, math.hypot(wx - x, wy - y))
            x, y = x + d * math.cos(yaw), y + d * math.sin(yaw)
            out.append((x, y, yaw))
    return out


def turn_to(pose, target_xy, turn_rad: float = 0.6):
    """Poses turning in place from ``pose`` until facing ``target_xy``."""
    x, y, yaw = pose
    want = math.atan2(target_xy[1] - y, target_xy[0] - x)
    out = []
    while True:
        d = (want - yaw + math.pi) % (2 * math.pi) - math.pi
        if abs(d) < 1e-6:
            return out
        yaw += max(-turn_rad, min(turn_rad, d))
        out.append((x, y, yaw))


def oracle_observations(world, frame, result, classes: Iterable[str], rng, *, min_pixels: int = 40,
                        sigma: tuple[float, float] = (0.02, 0.01), score: float = 0.95):
    """Observations of the visible objects of ``classes`` at their true centres plus noise.

    ``sigma`` is (a, b) of a standard deviation a + b * range per axis; the covariance says so. A
    perfect-association, unbiased lifter: tests of the map use it to separate mapping from perception.
    """
    import numpy as np

    from ..messages import Observation3D

    cam = np.asarray(frame.camera_pose.translation, dtype=float)
    out = []
    for det in oracle_detections(world, result.boxes, result.visible_pixels, classes, min_pixels=min_pixels, score=score):
        oid = next(i for i, b in result.boxes.items() if tuple(float(v) for v in b) == det.box and world.by_id[i].class_name == det.class_name)
        o = world.by_id[oid]
        p = np.asarray(o.position, dtype=float)
        rng_m = float(np.linalg.norm(p - cam))
        s = sigma[0] + sigma[1] * rng_m
        out.append(Observation3D(o.class_name, score, p + rng.normal(0.0, s, 3), np.asarray(o.size, dtype=float),
                                 np.eye(3) * s * s, frame.stamp_ns, rng_m, cam, det, result.visible_pixels.get(oid, 0)))
    return out


def oracle_observations_gt(world, frame, classes: Iterable[str], rng, *, min_pixels: int = 40,
                           sigma: tuple[float, float] = (0.02, 0.01), score: float = 0.95):
    """Like ``oracle_observations`` but from the frame's /sim/ground_truth dict (simulator or dataset).

    The true centre is moved into the frame's *believed* map (``frame.camera_pose`` composed with the
    inverse of the true camera pose), as a real lifter working from drifting odometry would place it.
    """
    import numpy as np

    from ..messages import Observation3D
    from ..transforms import Transform

    gt = frame.ground_truth or {}
    if "camera_pose" not in gt:
        return []
    to_believed = frame.camera_pose @ Transform.from_pose7(gt["camera_pose"]).inverse()
    cam = np.asarray(frame.camera_pose.translation, dtype=float)
    classes = set(classes)
    out = []
    for v in gt.get("visible", []):
        o = world.by_id.get(v["id"])
        if o is None or o.class_name not in classes or v.get("pixels", 0) < min_pixels:
            continue
        p = to_believed.apply(np.asarray(o.position, dtype=float))
        rng_m = float(np.linalg.norm(p - cam))
        s = sigma[0] + sigma[1] * rng_m
        det = Detection(o.class_name, tuple(float(b) for b in v["box"]), score, f"oracle_{o.class_name}")
        out.append(Observation3D(o.class_name, score, p + rng.normal(0.0, s, 3), np.asarray(o.size, dtype=float),
                                 np.eye(3) * s * s, frame.stamp_ns, rng_m, cam, det, int(v.get("pixels", 0))))
    return out
