"""The live topics, their ROS 2 types and rates, and how a ROS 2 name becomes a Zenoh key.

zenoh-bridge-ros2dds routes a ROS 2 topic ``/a/b`` on the Zenoh key ``a/b`` (the leading slash
dropped; with ``--namespace /ns`` the key is ``ns/a/b``), payloads are the DDS sample as it is (CDR
with its 4-byte encapsulation header), and services are Zenoh queryables on the service's key. The
same layout here means a ROS 2 Husky running that bridge talks to ``aptk live run`` directly.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigError
from ..sim.messages_ros import CAMERA_INFO, IMAGE, ODOMETRY, SCAN, STRING, TF
from ..sim.record import (TOPIC_DEPTH, TOPIC_INFO, TOPIC_INSTRUCTION, TOPIC_ODOM, TOPIC_RGB, TOPIC_SCAN, TOPIC_TF,
                          TOPIC_TF_STATIC, TOPIC_WORLD)

TWIST = "geometry_msgs/msg/Twist"
CLOCK = "rosgraph_msgs/msg/Clock"
BOOL = "std_msgs/msg/Bool"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"

TOPIC_CLOCK = "/clock"
TOPIC_CMD_VEL = "/cmd_vel"
TOPIC_ESTOP = "/e_stop"
TOPIC_STATUS = "/aptk/status"
TOPIC_MAP = "/aptk/semantic_map"
SERVICE_ARM = "/arm/execute"  # request/response: std_msgs/String JSON both ways (docs/live.md)


@dataclass(frozen=True)
class Topic:
    name: str
    msgtype: str
    rate_hz: float | None  # nominal, at --rate 1; None: on change
    direction: str  # "robot" (robot -> pipeline), "pipeline" (pipeline -> robot and viewers), "any"


TOPICS = (
    Topic(TOPIC_CLOCK, CLOCK, 50.0, "robot"),
    Topic(TOPIC_RGB, IMAGE, 15.0, "robot"),
    Topic(TOPIC_DEPTH, IMAGE, 15.0, "robot"),
    Topic(TOPIC_INFO, CAMERA_INFO, 15.0, "robot"),
    Topic(TOPIC_ODOM, ODOMETRY, 50.0, "robot"),
    Topic(TOPIC_SCAN, SCAN, 40.0, "robot"),
    Topic(TOPIC_TF, TF, 50.0, "robot"),
    Topic(TOPIC_TF_STATIC, TF, 1.0, "robot"),
    Topic(TOPIC_WORLD, STRING, 1.0, "robot"),
    Topic(TOPIC_CMD_VEL, TWIST, 20.0, "pipeline"),
    Topic(TOPIC_STATUS, STRING, None, "pipeline"),
    Topic(TOPIC_MAP, MARKER_ARRAY, None, "pipeline"),
    Topic(TOPIC_INSTRUCTION, STRING, None, "any"),
    Topic(TOPIC_ESTOP, BOOL, 1.0, "any"),
)
BY_NAME = {t.name: t for t in TOPICS}
# Bulk sensor data may be dropped when the link is congested (the newest image wins anyway); the
# clock, poses, commands and the rest are small and must arrive: sent blocking, at a higher priority.
BULK = frozenset({TOPIC_RGB, TOPIC_DEPTH, TOPIC_SCAN})


def key_of(topic: str, namespace: str = "/") -> str:
    """The Zenoh key of a ROS 2 name, as zenoh-bridge-ros2dds forms it."""
    if not topic.startswith("/"):
        raise ConfigError(f"topic {topic!r}: a ROS 2 name starts with '/'")
    ns = normalize_namespace(namespace)
    return topic[1:] if ns == "/" else f"{ns[1:]}/{topic[1:]}"


def normalize_namespace(namespace: str) -> str:
    ns = "/" + namespace.strip("/") if namespace.strip("/") else "/"
    if any(c in ns for c in "*$?#"):
        raise ConfigError(f"--namespace {namespace!r}: no wildcards ('*', '$', '?', '#') in a namespace")
    return ns
