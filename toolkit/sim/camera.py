"""The simulated Husky's sensor mounts: RealSense D435 colour intrinsics and the static TF chain.

Frames (REP 103/105): ``base_link`` sits on the ground plane under the robot's centre (x forward,
z up). The UR5 stands on the Husky's top plate; its arm is held in one fixed "look ahead and down"
pose, so the wrist camera is about 1.3 m above the floor, pitched 30 degrees down. The chain is
``base_link -> ur5_base_link -> ur5_tool0 -> camera_link -> camera_color_optical_frame`` plus
``base_link -> laser`` for the Hokuyo on the front bumper bar.
"""

from __future__ import annotations

import math

from ..messages import CameraIntrinsics
from ..transforms import Transform, quat_from_rpy

# D435 colour stream at 640x480 (factory calibrations are close to this: about 69 x 42 degrees on
# 1920x1080, cropped to 4:3 at 640x480 gives fx ~ 615).
D435_640 = CameraIntrinsics(640, 480, 615.0, 615.0, 320.0, 240.0)
MAX_SIZE = (640, 480)

BASE_FRAME = "base_link"
UR5_BASE_FRAME = "ur5_base_link"
WRIST_FRAME = "ur5_tool0"
CAMERA_LINK_FRAME = "camera_link"
OPTICAL_FRAME = "camera_color_optical_frame"
LASER_FRAME = "laser"

CAMERA_PITCH = math.radians(30.0)  # the fixed arm pose looks this far below the horizon

# base_link -> ur5_base_link: the arm's base on the top plate, a little ahead of the centre.
_BASE_TO_UR5 = Transform((0.30, 0.0, 0.38), (0.0, 0.0, 0.0, 1.0))
# ur5_base_link -> tool0 for the fixed joint angles: wrist raised and forward, tool x axis looking
# ahead and pitched down (positive pitch about y turns x towards -z).
_UR5_TO_WRIST = Transform((0.15, 0.0, 0.88), quat_from_rpy(0.0, CAMERA_PITCH, 0.0))
# tool0 -> camera_link: the camera bracket on the wrist flange.
_WRIST_TO_CAMERA = Transform((0.04, 0.0, 0.05), (0.0, 0.0, 0.0, 1.0))
# camera_link (x forward, z up) -> optical (z forward, x right, y down), as realsense2_camera publishes.
_CAMERA_TO_OPTICAL = Transform((0.0, 0.0, 0.0), quat_from_rpy(-math.pi / 2, 0.0, -math.pi / 2))
# base_link -> laser: Hokuyo UTM-30LX on the front bumper bar, 0.3 m above the floor.
_BASE_TO_LASER = Transform((0.42, 0.0, 0.30), (0.0, 0.0, 0.0, 1.0))


def default_intrinsics(width: int = 320, height: int = 240) -> CameraIntrinsics:
    """RealSense D435 colour intrinsics scaled to ``width`` x ``height`` (4:3, up to 640x480)."""
    return D435_640.scaled(int(width), int(height))


def static_tf_chain() -> list[tuple[str, str, Transform]]:
    """Every static transform as (parent, child, parent <- child), in the order /tf_static lists them."""
    return [
        (BASE_FRAME, UR5_BASE_FRAME, _BASE_TO_UR5),
        (UR5_BASE_FRAME, WRIST_FRAME, _UR5_TO_WRIST),
        (WRIST_FRAME, CAMERA_LINK_FRAME, _WRIST_TO_CAMERA),
        (CAMERA_LINK_FRAME, OPTICAL_FRAME, _CAMERA_TO_OPTICAL),
        (BASE_FRAME, LASER_FRAME, _BASE_TO_LASER),
    ]


def camera_in_base() -> Transform:
    """base_link <- camera_color_optical_frame through the fixed arm pose."""
    return _BASE_TO_UR5 @ _UR5_TO_WRIST @ _WRIST_TO_CAMERA @ _CAMERA_TO_OPTICAL


def laser_in_base() -> Transform:
    """base_link <- laser."""
    return _BASE_TO_LASER


def camera_pose_from_base(base_pose: Transform) -> Transform:
    """map <- camera optical frame for a robot at ``base_pose`` (map <- base_link)."""
    return base_pose @ camera_in_base()
