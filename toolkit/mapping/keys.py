"""The keys of the particle filter's internals: association entries and hypothesis parents.

``StrEnum`` members, so they hash and compare as the one-letter strings they stand for: an association
signature (a tuple of entries) groups particles the same way whichever is used.
"""

from __future__ import annotations

from enum import StrEnum


class Assoc(StrEnum):
    """What observation k of a frame was associated with (an entry ``(k, kind, ...)``)."""

    LANDMARK = "L"  # (k, LANDMARK, j): landmark j of the metric layer
    HYPOTHESIS = "H"  # (k, HYPOTHESIS, mean, cov): a language hypothesis, now a new landmark with that prior
    NEW = "N"  # (k, NEW): a new landmark


class Parent(StrEnum):
    """What a hypothesized object hangs off (``(kind, key)``): a seen landmark or another hypothesis."""

    LANDMARK = "L"  # (LANDMARK, landmark index)
    PREDICTED = "P"  # (PREDICTED, predicted object id)
