"""Topic profiles: which topic of a log plays which role (rgb, depth, odometry, tf, ...).

A profile (YAML, ``profiles/<name>.yaml`` bundled, or any file) lists candidate topics per role.
``resolve_roles`` applies, in order: ``--topic role=/name`` overrides (``role=`` leaves a role out),
the profile's candidates (first present wins), then auto-detection by message type where exactly one
unassigned topic fits; several fitting topics are an error that lists them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..errors import IngestError
from ..yamlpos import bundled_or_path, safe_load

PROFILE_DIR = Path(__file__).with_name("profiles")

IMAGE = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
TF = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
STRING = ("std_msgs/msg/String",)
ROLE_TYPES: dict[str, tuple[str, ...]] = {
    "rgb": IMAGE,
    "depth": IMAGE,
    "camera_info": ("sensor_msgs/msg/CameraInfo",),
    "odometry": ("nav_msgs/msg/Odometry",),
    "tf": TF,
    "tf_static": TF,
    "scan": ("sensor_msgs/msg/LaserScan",),
    "instruction": STRING,
    "ground_truth": STRING,
    "world": STRING,
}
ROLES = tuple(ROLE_TYPES)
# std_msgs/String says nothing about what it carries: those roles come from the profile or --topic only.
NOT_AUTO = {"instruction", "ground_truth", "world"}


@dataclass(frozen=True)
class Profile:
    name: str
    roles: dict[str, tuple[str, ...]]
    description: str = ""
    source: str = ""


def bundled_profiles() -> list[str]:
    return sorted(p.stem for p in PROFILE_DIR.glob("*.yaml"))


def load_profile(name_or_path: str | Path) -> Profile:
    s = str(name_or_path)
    path = bundled_or_path(s, PROFILE_DIR)
    if not path.is_file():
        raise IngestError(f"no topic profile {s!r}: not a file, and the bundled profiles are {', '.join(bundled_profiles())}")
    try:
        d = safe_load(path.read_text(encoding="utf-8"))
    except Exception as e:  # noqa: BLE001 - yaml errors
        raise IngestError(f"{path}: not valid YAML: {e}") from None
    if not isinstance(d, dict) or not isinstance(d.get("roles"), dict):
        raise IngestError(f"{path}: a profile is a mapping with a 'roles' mapping (role: [topics])")
    roles: dict[str, tuple[str, ...]] = {}
    for role, topics in d["roles"].items():
        if role not in ROLE_TYPES:
            raise IngestError(f"{path}: unknown role {role!r}; the roles are {', '.join(ROLES)}")
        if isinstance(topics, str):
            topics = [topics]
        if not isinstance(topics, list) or not all(isinstance(t, str) for t in topics):
            raise IngestError(f"{path}: role {role!r} must list topic names")
        roles[role] = tuple(topics)
    return Profile(str(d.get("name", path.stem)), roles, str(d.get("description", "")), str(path))


def parse_overrides(items: list[str] | None) -> dict[str, str | None]:
    """``["rgb=/cam", "scan="]`` -> ``{"rgb": "/cam", "scan": None}``."""
    out: dict[str, str | None] = {}
    for it in items or []:
        role, sep, topic = it.partition("=")
        role = role.strip()
        if not sep or role not in ROLE_TYPES:
            raise IngestError(f"--topic {it!r}: expected ROLE=/topic (or ROLE= to leave it out); roles: {', '.join(ROLES)}")
        out[role] = topic.strip() or None
    return out


@dataclass(frozen=True)
class RoleMatch:
    role: str
    topic: str
    msgtype: str
    how: str  # "override", "profile" or "auto"


def _auto_fits(role: str, topic: str) -> bool:
    low = topic.lower()
    if role == "depth":
        return "depth" in low
    if role == "rgb":
        return "depth" not in low
    if role == "tf_static":
        return "static" in low
    if role == "tf":
        return "static" not in low
    return True


def _listing(topics: dict[str, str]) -> str:
    return ", ".join(f"{t} ({ty})" for t, ty in sorted(topics.items())) or "none"


def resolve_roles(topics: dict[str, str], profile: Profile, overrides: dict[str, str | None] | None = None) -> dict[str, RoleMatch]:
    """Map roles to topics of a log (``topics``: name -> message type)."""
    overrides = overrides or {}
    out: dict[str, RoleMatch] = {}
    used: set[str] = set()
    for role, topic in overrides.items():
        if topic is None:
            continue
        if topic not in topics:
            raise IngestError(f"--topic {role}={topic}: the log has no topic {topic}; topics present: {_listing(topics)}")
        if topics[topic] not in ROLE_TYPES[role]:
            raise IngestError(
                f"--topic {role}={topic}: its type is {topics[topic]}, but role {role} reads {' or '.join(ROLE_TYPES[role])}"
            )
        out[role] = RoleMatch(role, topic, topics[topic], "override")
        used.add(topic)
    for role in ROLES:
        if role in out or role in overrides:
            continue
        for topic in profile.roles.get(role, ()):
            if topic in topics and topic not in used and topics[topic] in ROLE_TYPES[role]:
                out[role] = RoleMatch(role, topic, topics[topic], "profile")
                used.add(topic)
                break
    for role in ROLES:
        if role in out or role in overrides or role in NOT_AUTO:
            continue
        cands = sorted(t for t, ty in topics.items() if t not in used and ty in ROLE_TYPES[role] and _auto_fits(role, t))
        if len(cands) == 1:
            out[role] = RoleMatch(role, cands[0], topics[cands[0]], "auto")
            used.add(cands[0])
        elif len(cands) > 1:
            raise IngestError(
                f"role {role} is ambiguous: the profile {profile.name!r} names none of the log's topics and several fit "
                f"by type: {_listing({c: topics[c] for c in cands})}; choose one with --topic {role}=TOPIC "
                f"(or --topic {role}= to leave it out)"
            )
    if not out:
        raise IngestError(
            f"none of the roles ({', '.join(ROLES)}) was found: the profile {profile.name!r} names none of the log's "
            f"topics and no topic has a role's type; topics present: {_listing(topics)}; "
            f"map topics with --topic ROLE=TOPIC"
        )
    return out
