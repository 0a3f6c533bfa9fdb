"""What the pipeline publishes besides ``/cmd_vel``: the semantic map as a MarkerArray (RViz,
Foxglove) and the status as JSON in a ``std_msgs/String`` (docs/live.md lists its fields)."""

from __future__ import annotations

from ..messages import WorldHypothesis
from ..transforms import quat_from_yaw
from .codec import Codec

SEEN_RGBA = (0.1, 0.7, 0.2, 0.8)
PREDICTED_RGBA = (0.9, 0.6, 0.1, 0.4)
TARGET_RGBA = (0.9, 0.1, 0.1, 0.9)


def marker_array(codec: Codec, world: WorldHypothesis | None, stamp_ns: int, target_id: str | None = None):
    """One CUBE and one TEXT marker per object of the top world (a DELETEALL first, so gone objects go)."""
    T, M = codec.T, codec.msgs
    Marker = T["visualization_msgs/msg/Marker"]
    # the Marker constants of visualization_msgs/msg/Marker (the typestore's class carries them untyped)
    ARROW, CUBE, TEXT, ADD, DELETEALL = 0, 1, 9, 0, 3
    P, Q, V, C = (T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Vector3"],
                  T["std_msgs/msg/ColorRGBA"])
    Pose = T["geometry_msgs/msg/Pose"]
    D = T["builtin_interfaces/msg/Duration"]

    def marker(mid: int, kind: int, action: int, ns: str, pose=None, scale=(0.0, 0.0, 0.0), rgba=(0, 0, 0, 0), text=""):
        return Marker(header=M.header(stamp_ns, "map"), ns=ns, id=mid, type=kind, action=action,
                      pose=pose or Pose(position=P(x=0.0, y=0.0, z=0.0), orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0)),
                      scale=V(x=float(scale[0]), y=float(scale[1]), z=float(scale[2])),
                      color=C(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]), a=float(rgba[3])),
                      lifetime=D(sec=0, nanosec=0), frame_locked=False, points=[], colors=[], texture_resource="",
                      texture=T["sensor_msgs/msg/CompressedImage"](header=M.header(0, ""), format="", data=_empty()),
                      uv_coordinates=[], text=text, mesh_resource="",
                      mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=_empty()),
                      mesh_use_embedded_materials=False)

    out = [marker(0, ARROW, DELETEALL, "aptk")]
    for i, o in enumerate(world.objects if world is not None else ()):
        qx, qy, qz, qw = quat_from_yaw(o.yaw)
        pose = Pose(position=P(x=float(o.position[0]), y=float(o.position[1]), z=float(o.position[2])),
                    orientation=Q(x=qx, y=qy, z=qz, w=qw))
        rgba = TARGET_RGBA if o.id == target_id else (PREDICTED_RGBA if o.is_predicted else SEEN_RGBA)
        out.append(marker(2 * i + 1, CUBE, ADD, "objects", pose, o.size, rgba))
        label = f"{o.class_name}{'?' if o.is_predicted else ''} {o.existence:.2f}"
        tpose = Pose(position=P(x=float(o.position[0]), y=float(o.position[1]), z=float(o.position[2] + o.size[2] / 2 + 0.15)),
                     orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0))
        out.append(marker(2 * i + 2, TEXT, ADD, "labels", tpose, (0.0, 0.0, 0.15), (1, 1, 1, 1), label))
    return T["visualization_msgs/msg/MarkerArray"](markers=out)


def _empty():
    import numpy as np

    return np.zeros(0, np.uint8)
