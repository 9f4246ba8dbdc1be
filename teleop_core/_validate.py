"""Argument checks shared by teleop_core: shape and finiteness, with errors naming the argument.

Every public function of teleop_core that takes arrays from outside passes them through
:func:`as_array`, so that a wrongly shaped or non-finite input raises a ``ValueError`` that names
the offending argument instead of propagating NaN into a torque.
"""

from __future__ import annotations

import numpy as np

from teleop_core._types import ArrayLike

__all__ = ["as_array", "as_unit_quaternion"]

#: Tolerance on |‖ε‖ − 1| above which a quaternion is rejected rather than normalised.
UNIT_TOLERANCE = 1e-3


def as_array(name: str, value: ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``value`` as a float64 array of ``shape``; raise ``ValueError`` naming ``name``."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not a numeric array ({exc})") from None
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: contains non-finite values")
    return arr


def as_unit_quaternion(name: str, value: ArrayLike) -> np.ndarray:
    """Return ``value`` as a unit quaternion, scalar-last.

    Norms within :data:`UNIT_TOLERANCE` of one are normalised (round-off from integration or
    a float32 transport); anything further away is rejected, because it means the caller passed
    something that is not an orientation.
    """
    eps = as_array(name, value, (4,))
    norm = float(np.sqrt(eps @ eps))
    if abs(norm - 1.0) > UNIT_TOLERANCE:
        raise ValueError(f"{name}: not a unit quaternion (norm {norm:.6g})")
    return eps / norm
