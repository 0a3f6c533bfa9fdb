"""Common random numbers for the semantic map: one seeded stream per random decision.

With one shared generator, a single extra detection (EP runs more detectors than AP) shifts every later
draw: association, hypothesis placement and resampling all change, and two runs of one world differ
for reasons unrelated to what they saw. ``DecisionStreams`` gives each decision its own stream, keyed
by what the decision is about: (kind, map frame, event within the frame, particle, class, ordinal of
the observation among those of its class). AP and EP runs of one world and seed then draw the same
numbers for the same decision wherever their maps agree, and differ only where the map's content does.

``SequentialStreams`` is the plain single generator (every key ignored), for callers that pass an rng.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

KINDS = {"associate": 1, "hypothesis": 2, "resample": 3}


class Streams(Protocol):
    def rng(self, kind: str, *key: int) -> np.random.Generator: ...

    def uniform(self, kind: str, *key: int) -> float: ...


class DecisionStreams:
    """A fresh generator per decision, from ``SeedSequence(seed, spawn_key=(kind, *key))``."""

    def __init__(self, seed: int) -> None:
        self.seed = int(seed)

    def _seq(self, kind: str, key: tuple[int, ...]) -> np.random.SeedSequence:
        return np.random.SeedSequence(self.seed, spawn_key=(KINDS[kind],) + tuple(int(k) for k in key))

    def rng(self, kind: str, *key: int) -> np.random.Generator:
        return np.random.default_rng(self._seq(kind, key))

    def uniform(self, kind: str, *key: int) -> float:
        """One draw in [0, 1) (cheaper than building a generator: 53 bits of the sequence's state)."""
        s = self._seq(kind, key).generate_state(1, np.uint64)[0]
        return float(int(s) >> 11) / float(1 << 53)


class SequentialStreams:
    """Every decision from one generator, in call order (the keys are ignored)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self._rng = rng

    def rng(self, kind: str, *key: int) -> np.random.Generator:
        return self._rng

    def uniform(self, kind: str, *key: int) -> float:
        return float(self._rng.random())
