"""Value checks shared by the pydantic validators and the fast decoder.

Both paths call the same functions on the same contiguous float block, so a value is
rejected by the constructor exactly when, and for the same reason as, the decoder rejects
it. Failures raise :class:`~teleop_core.messages.errors.MessageValueError` with reason
``"non_finite"`` or ``"out_of_range"``.
"""

from __future__ import annotations

import math

import numpy as np

from teleop_core.messages.errors import MessageValueError

__all__ = ["MAX_DOF", "check_block", "check_dof", "check_flags", "check_unit_quaternion"]

#: Largest number of joints a JointState or TorqueCommand may carry.
MAX_DOF = 16

#: Segment table of a float block: (field name, start, stop).
Segments = tuple[tuple[str, int, int], ...]


def check_block(values: np.ndarray, bounds: np.ndarray, segments: Segments) -> None:
    """Every value finite and ``|value| <= bound``; the fast path is one vector compare.

    ``NaN <= b`` is false, so one vectorised compare covers finiteness and bounds; only on failure
    do we look for the first offending field to report it (non-finite wins over range).
    """
    if np.count_nonzero(np.abs(values) <= bounds) == values.shape[0]:
        return
    bad = ~np.isfinite(values)
    reason = "non_finite" if bad.any() else "out_of_range"
    if reason == "out_of_range":
        bad = np.abs(values) > bounds
    index = int(np.flatnonzero(bad)[0])
    for name, start, stop in segments:
        if start <= index < stop:
            raise MessageValueError(
                reason,
                f"{name}[{index - start}] = {values[index]!r} "
                f"({'not finite' if reason == 'non_finite' else f'bound {bounds[index]:g}'})",
            )
    raise MessageValueError(reason, f"value {index} = {values[index]!r}")  # pragma: no cover


def check_unit_quaternion(name: str, eps: np.ndarray, tolerance: float) -> None:
    """``| ‖ε‖ − 1 | <= tolerance`` (the same rule as ``_validate.as_unit_quaternion``)."""
    e1, e2, e3, e4 = eps.tolist()
    norm = math.sqrt(e1 * e1 + e2 * e2 + e3 * e3 + e4 * e4)
    if not abs(norm - 1.0) <= tolerance:
        raise MessageValueError("out_of_range", f"{name}: not a unit quaternion (norm {norm:.6g})")


def check_dof(name: str, dof: int) -> None:
    """A joint vector has 1..MAX_DOF entries."""
    if not 1 <= dof <= MAX_DOF:
        raise MessageValueError("out_of_range", f"{name}: dof must be 1..{MAX_DOF}, got {dof}")


def check_flags(name: str, value: int, allowed_bits: int) -> None:
    """No bit outside ``allowed_bits`` is set."""
    if value & ~allowed_bits:
        raise MessageValueError(
            "out_of_range", f"{name}: undefined bits {value & ~allowed_bits:#x} set"
        )
