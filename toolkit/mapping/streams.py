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

    PREFIXES_KEPT = 512  # mixed pools of keys' leading parts kept for the draws that share them

    def __init__(self, seed: int) -> None:
        self.seed = int(seed)
        self._pools: dict[tuple[int, ...], tuple[tuple[int, ...], int]] = {}
        self._seeded: tuple[tuple[int, ...], int] | None = None

    def _seq(self, kind: str, key: tuple[int, ...]) -> np.random.SeedSequence:
        return np.random.SeedSequence(self.seed, spawn_key=(KINDS[kind],) + tuple(int(k) for k in key))

    def rng(self, kind: str, *key: int) -> np.random.Generator:
        return np.random.default_rng(self._seq(kind, key))

    def uniform(self, kind: str, *key: int) -> float:
        """One draw in [0, 1): the top 53 bits of ``SeedSequence(seed, spawn_key=(kind, *key))
        .generate_state(1, np.uint64)``, bit for bit, computed by the sequence's own mixing in Python
        with the pool after the key's leading part kept: the draws of one frame share all but the last
        two parts of their keys (a particle's observations: class and ordinal), so each costs a sixth of
        building the ``SeedSequence`` (tests/mapping/test_streams.py checks it against numpy's)."""
        full = (KINDS[kind],) + tuple(int(k) for k in key)
        head = full[:-2]
        pool = self._pools.get(head)
        if pool is None:
            if self._seeded is None:
                self._seeded = _seeded_pool(self.seed)
            if len(self._pools) >= self.PREFIXES_KEPT:
                self._pools.clear()
            pool = self._pools[head] = _mixed(self._seeded, head)
        return _top53(_mixed(pool, full[len(head):]))


class SequentialStreams:
    """Every decision from one generator, in call order (the keys are ignored)."""

    def __init__(self, rng: np.random.Generator) -> None:
        self._rng = rng

    def rng(self, kind: str, *key: int) -> np.random.Generator:
        return self._rng

    def uniform(self, kind: str, *key: int) -> float:
        return float(self._rng.random())


# numpy's SeedSequence hash (numpy/random/bit_generator.pyx: hashmix, mix, mix_entropy, generate_state)
# for a pool of 4 words and a non-empty spawn key: the entropy is the seed's 32-bit words, padded to the
# pool, then the key's; the pool takes the first four, mixes them together, then mixes in each word left.
# The multiplier of ``hashmix`` moves on with every call, so a pool carries it: (pool words, multiplier).
_M32 = 0xFFFFFFFF
_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43B0D7E5, 0x931E8875, 0x8B51F9DD, 0x58F38DED
_MIX_L, _MIX_R, _XSHIFT = 0xCA01F9DD, 0x4973F715, 16


def _words(n: int) -> tuple[int, ...]:
    """An integer's 32-bit words, least significant first (0 is one word), as SeedSequence reads it."""
    if n < 0:
        raise ValueError(f"SeedSequence entropy must be non-negative, got {n}")
    out = [n & _M32] if n == 0 else []
    while n:
        out.append(n & _M32)
        n >>= 32
    return tuple(out)


def _hashmix(value: int, mult: int) -> tuple[int, int]:
    value ^= mult
    mult = (mult * _MULT_A) & _M32
    value = (value * mult) & _M32
    return value ^ (value >> _XSHIFT), mult


def _mix(x: int, y: int) -> int:
    r = (_MIX_L * x - _MIX_R * y) & _M32
    return r ^ (r >> _XSHIFT)


def _seeded_pool(seed: int) -> tuple[tuple[int, ...], int]:
    run = list(_words(int(seed)))
    run += [0] * (4 - len(run))
    mult = _INIT_A
    pool = []
    for w in run[:4]:
        v, mult = _hashmix(w, mult)
        pool.append(v)
    for src in range(4):
        for dst in range(4):
            if src != dst:
                v, mult = _hashmix(pool[src], mult)
                pool[dst] = _mix(pool[dst], v)
    return _mixed((tuple(pool), mult), run[4:], words=True)


def _mixed(state: tuple[tuple[int, ...], int], parts, *, words: bool = False) -> tuple[tuple[int, ...], int]:
    """``state`` with each part (an integer's words, or single words with ``words``) mixed into every pool word."""
    pool, mult = list(state[0]), state[1]
    for part in parts:
        for w in ((part,) if words else _words(part)):
            for dst in range(4):
                v, mult = _hashmix(w, mult)
                pool[dst] = _mix(pool[dst], v)
    return tuple(pool), mult


def _top53(state: tuple[tuple[int, ...], int]) -> float:
    """``generate_state(1, np.uint64)`` of the pool (two 32-bit words, little endian), its top 53 bits in [0, 1)."""
    mult, out = _INIT_B, []
    for w in state[0][:2]:
        v = w ^ mult
        mult = (mult * _MULT_B) & _M32
        v = (v * mult) & _M32
        out.append(v ^ (v >> _XSHIFT))
    return float((out[0] | (out[1] << 32)) >> 11) / float(1 << 53)
