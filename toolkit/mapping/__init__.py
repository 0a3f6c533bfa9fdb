"""Semantic mapping: a Rao-Blackwellized particle filter over semantic graphs with a GTSAM metric layer."""

from .config import MapConfig
from .semantic_map import SemanticMap

__all__ = ["MapConfig", "SemanticMap"]
