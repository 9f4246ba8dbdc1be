"""Counter-based random numbers: a draw is a pure function of (seed, stream, tick, salt).

Impairment decisions in lockstep must not depend on arrival order or wall time, so there is
no generator state to advance: every draw hashes its coordinates with SplitMix64 (Steele,
Lea & Flood 2014, the finaliser of Java's ``SplittableRandom``). Strings are folded in with
CRC-32 (Python's ``hash`` of a str is salted per process, so it is never used). The same
function exists for one tick (:func:`uniform`, plain Python, about 1 µs) and for an array of
ticks (:func:`uniforms`, numpy); the two agree bit for bit.
"""

from __future__ import annotations

import zlib

import numpy as np

__all__ = ["draw_key", "uniform", "uniforms"]

_MASK = (1 << 64) - 1
_GOLDEN = 0x9E3779B97F4A7C15
_M1 = 0xBF58476D1CE4E5B9
_M2 = 0x94D049BB133111EB
_INV_2_53 = 1.0 / (1 << 53)


def _mix(z: int) -> int:
    z = (z + _GOLDEN) & _MASK
    z = ((z ^ (z >> 30)) * _M1) & _MASK
    z = ((z ^ (z >> 27)) * _M2) & _MASK
    return z ^ (z >> 31)


def draw_key(seed: int, stream: str, salt: str) -> int:
    """The 64-bit key of one family of draws: an impairment (``salt``) on one stream."""
    z = _mix(seed & _MASK)
    z = _mix(z ^ zlib.crc32(stream.encode()))
    return _mix(z ^ zlib.crc32(salt.encode()))


def uniform(key: int, tick: int, index: int = 0) -> float:
    """A uniform draw in [0, 1) for ``tick`` (and a sub-draw ``index``) of the family ``key``."""
    z = _mix(key ^ _mix((tick & _MASK) ^ _mix(index & _MASK)))
    return (z >> 11) * _INV_2_53


def _mix_np(z: np.ndarray) -> np.ndarray:
    z = z + np.uint64(_GOLDEN)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(_M1)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(_M2)
    return z ^ (z >> np.uint64(31))


def uniforms(key: int, ticks, index: int = 0) -> np.ndarray:
    """:func:`uniform` for every tick of ``ticks`` (an integer array), vectorised."""
    t = np.asarray(ticks, dtype=np.int64).astype(np.uint64)
    with np.errstate(over="ignore"):
        inner = _mix_np(t ^ np.uint64(_mix(index & _MASK)))
        z = _mix_np(np.uint64(key) ^ inner)
    return (z >> np.uint64(11)).astype(np.float64) * _INV_2_53
