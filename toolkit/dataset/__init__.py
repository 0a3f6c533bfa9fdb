"""The aptk dataset format and its lazy reader: ``Dataset.open(path).frames()``."""

from .reader import Dataset

__all__ = ["Dataset"]
