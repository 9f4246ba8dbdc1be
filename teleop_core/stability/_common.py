"""Input checks shared by the stability measures."""

from __future__ import annotations

import numpy as np

from teleop_core._types import ArrayLike
from teleop_core._validate import as_array


def _vector(name: str, value: ArrayLike) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not a numeric array ({exc})") from None
    if arr.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array, got shape {arr.shape}")
    return as_array(name, arr, arr.shape)


def _gain(name: str, value: ArrayLike, k: int) -> np.ndarray:
    """A k×k gain matrix from a diagonal (shape (k,)) or a full matrix (k, k)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 1:
        return np.diag(as_array(name, arr, (k,)))
    return as_array(name, arr, (k, k))


def _quad(x: np.ndarray, K: np.ndarray) -> float:
    return 0.5 * float(x @ K @ x)


def _positive(name: str, value: float, strict: bool = True) -> float:
    v = float(as_array(name, value, ()))
    if v < 0.0 or (strict and v == 0.0):
        raise ValueError(f"{name}: must be {'> 0' if strict else '>= 0'}, got {v}")
    return v
