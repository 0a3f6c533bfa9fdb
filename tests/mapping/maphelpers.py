"""Helpers for mapping tests: synthetic frames (pinhole camera on the Husky mount) and observations."""

from __future__ import annotations

import numpy as np


from toolkit.messages import CameraIntrinsics, Frame, Observation3D
from toolkit.transforms import Transform

K = CameraIntrinsics(320, 240, 307.5, 307.5, 160.0, 120.0)
# base_link <- camera optical: 1.1 m up, looking ahead and 30 degrees down (as the simulated arm)
_PITCH = np.radians(30.0)


def camera_in_base() -> Transform:
    # optical axes in base: z forward-down, x right, y down-back
    c, s = np.cos(_PITCH), np.sin(_PITCH)
    z = np.array([c, 0.0, -s])
    x = np.array([0.0, -1.0, 0.0])
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, :3] = np.column_stack([x, y, z])
    m[:3, 3] = (0.5, 0.0, 1.1)
    return Transform.from_matrix(m)


def make_frame(x: float, y: float, yaw: float, stamp_ns: int, depth: np.ndarray | float = 0.0, index: int = -1) -> Frame:
    base = Transform.from_xy_yaw(x, y, yaw)
    d = np.full((K.height, K.width), depth, np.float32) if np.isscalar(depth) else depth
    rgb = np.zeros((K.height, K.width, 3), np.uint8)
    return Frame(stamp_ns, K, base @ camera_in_base(), base, rgb, d, index=index)


def make_obs(cls: str, p, sigma: float = 0.03, score: float = 0.9, extent=(0.2, 0.2, 0.2), stamp_ns: int = 0) -> Observation3D:
    return Observation3D(cls, score, np.asarray(p, float), np.asarray(extent, float), np.eye(3) * sigma**2, stamp_ns, 2.0, np.zeros(3))




def sim_or_skip():
    """The simulator's world, renderer and camera mount, or skip the test when they are not there."""
    import pytest

    try:
        from toolkit.sim.camera import camera_pose_from_base, default_intrinsics
        from toolkit.sim.render import Renderer
        from toolkit.sim.world import load_world

        world = load_world("indoor-controlled")
    except Exception as e:  # the simulator is another engineer's area
        pytest.skip(f"simulator not available: {e}")
    k = default_intrinsics()
    return world, Renderer(world, k, seed=0), k, camera_pose_from_base


def rendered_frames(world, renderer, k, camera_pose_from_base, poses, dt_ns=200_000_000):
    """Frames along ``poses`` (x, y, yaw), each with its render result and a /sim/ground_truth dict."""
    for i, (x, y, yaw) in enumerate(poses):
        base = Transform.from_xy_yaw(x, y, yaw)
        cam = camera_pose_from_base(base)
        rr = renderer.render(cam)
        gt = {"stamp_ns": i * dt_ns, "robot_pose": base.as_pose7(), "camera_pose": cam.as_pose7(),
              "visible": [{"id": oid, "class": world.by_id[oid].class_name, "box": list(b), "pixels": rr.visible_pixels.get(oid, 0)}
                          for oid, b in rr.boxes.items()]}
        yield Frame(i * dt_ns, k, cam, base, rr.rgb, rr.depth, ground_truth=gt, index=i), rr
