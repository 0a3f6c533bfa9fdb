"""The fixed catalogue of object classes and spatial relations shared by every stage.

The simulator gives each class its own shape, colour and texture; detectors are trained one per class;
the language models ground words to these names. Names are snake_case identifiers; ``words`` are how
people say them.
"""

from __future__ import annotations

from dataclasses import dataclass

from .messages import BehaviorType


@dataclass(frozen=True)
class ObjectClass:
    name: str
    words: tuple[str, ...]  # surface forms, singular, most common first
    size: tuple[float, float, float]  # default extent x, y, z in metres
    container: bool = False  # open-top: objects may sit inside it
    support: bool = False  # flat top: objects may sit on it
    resizable: bool = False  # a world spec may give its own size


CLASSES: tuple[ObjectClass, ...] = (
    ObjectClass("ball", ("ball",), (0.12, 0.12, 0.12)),
    ObjectClass("box", ("box", "container", "crate"), (0.50, 0.40, 0.35), container=True, resizable=True),
    ObjectClass("crackers_box", ("crackers box", "cracker box", "box of crackers"), (0.16, 0.06, 0.21)),
    ObjectClass("drill", ("drill", "power drill"), (0.18, 0.07, 0.20)),
    ObjectClass("mug", ("mug", "cup"), (0.09, 0.09, 0.10)),
    ObjectClass("bottle", ("bottle",), (0.07, 0.07, 0.25)),
    ObjectClass("bowl", ("bowl",), (0.16, 0.16, 0.07)),
    ObjectClass("can", ("can", "soda can"), (0.07, 0.07, 0.12)),
    ObjectClass("chair", ("chair",), (0.45, 0.45, 0.85), support=True),
    ObjectClass("table", ("table", "desk"), (1.00, 0.60, 0.72), support=True, resizable=True),
    ObjectClass("cone", ("cone", "traffic cone"), (0.30, 0.30, 0.45)),
    ObjectClass("barrel", ("barrel", "drum"), (0.55, 0.55, 0.85)),
    ObjectClass("bucket", ("bucket", "pail"), (0.30, 0.30, 0.30), container=True),
    ObjectClass("backpack", ("backpack", "bag"), (0.30, 0.18, 0.42)),
    ObjectClass("book", ("book",), (0.16, 0.23, 0.04)),
    ObjectClass("hammer", ("hammer",), (0.30, 0.10, 0.04)),
    ObjectClass("banana", ("banana",), (0.18, 0.05, 0.04)),
    ObjectClass("apple", ("apple",), (0.08, 0.08, 0.08)),
    ObjectClass("plant", ("plant", "potted plant"), (0.35, 0.35, 0.70)),
    ObjectClass("laptop", ("laptop", "computer"), (0.34, 0.24, 0.25)),
)

CLASS_NAMES: tuple[str, ...] = tuple(c.name for c in CLASSES)
BY_NAME: dict[str, ObjectClass] = {c.name: c for c in CLASSES}
CONTAINERS: frozenset[str] = frozenset(c.name for c in CLASSES if c.container)
SUPPORTS: frozenset[str] = frozenset(c.name for c in CLASSES if c.support or c.container)

# Spatial relations the annotation and behavior models use. ``inside``, ``on`` and ``near`` are
# also derived from simulator geometry as ground truth.
RELATIONS: tuple[str, ...] = ("inside", "on", "near", "left_of", "right_of", "in_front_of", "behind")

BEHAVIOR_TYPES: tuple[str, ...] = tuple(t.value for t in BehaviorType)  # navigate, retrieve, pickup


def class_index(name: str) -> int:
    """Index of a class name in ``CLASS_NAMES``; raises KeyError for unknown names."""
    return CLASS_NAMES.index(name)
