"""Why a message is rejected: the reasons, the exceptions, the sanity bounds and the checks.

Two kinds of rejection exist. *Decode* reasons say the bytes are not an acceptable message
(:class:`DecodeError`); *filter* reasons say a well-formed message is not wanted now
(:class:`~teleop_wire.filter.StreamFilter`). Both are counted in the same
:class:`~teleop_wire.receive.RejectionCounters`, so the reason strings are one set.

The value checks are shared by the pydantic validators and the fast decoder: both call the
same functions on the same contiguous float block, so a value is rejected by the constructor
exactly when, and for the same reason as, the decoder rejects it. Failures raise
:class:`MessageValueError` with reason ``"non_finite"`` or ``"out_of_range"``.

The sanity bounds (:class:`SanityLimits`) reject values no healthy sender produces (a flipped
exponent bit, a diverged simulation) before they reach a control law: garbage detection, not
safety limits. They are deliberately loose; the controllers apply their own, much tighter,
torque, force and velocity limits after every control law. Receivers may pass their own
:class:`SanityLimits` to :func:`~teleop_wire.decode`.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from teleop_core._validate import UNIT_TOLERANCE

__all__ = [
    "DECODE_REASONS",
    "DEFAULT_LIMITS",
    "FILTER_REASONS",
    "MAX_DOF",
    "REASONS",
    "DecodeError",
    "MessageValueError",
    "SanityLimits",
    "check_block",
    "check_dof",
    "check_echo",
    "check_energy",
    "check_flags",
    "check_unit_quaternion",
    "reason_of",
]

# --- Reasons and exceptions -------------------------------------------------------------

#: Reasons a buffer fails to decode (see docs/protocol.md, "Validation").
DECODE_REASONS: Final = ("undecodable", "wrong_version", "wrong_type", "non_finite", "out_of_range")
#: Reasons a decoded message is dropped by a stream filter.
FILTER_REASONS: Final = ("duplicate", "out_of_order", "stale", "wrong_sender")
#: Every reason, in the order snapshots list them.
REASONS: Final = DECODE_REASONS + FILTER_REASONS


class DecodeError(ValueError):
    """The bytes are not a valid message; ``reason`` is one of :data:`DECODE_REASONS`."""

    __slots__ = ("reason",)

    def __init__(self, reason: str, detail: str = "") -> None:
        if reason not in DECODE_REASONS:
            raise ValueError(f"unknown decode reason {reason!r}")
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


class MessageValueError(ValueError):
    """A field value breaks a schema rule; raised inside pydantic validators and the codec.

    Carries the same ``reason`` the decoder reports, so that a value is rejected for the same
    reason whether it arrives through the constructor or through :func:`decode`.
    """

    def __init__(self, reason: str, detail: str) -> None:
        if reason not in DECODE_REASONS:
            raise ValueError(f"unknown decode reason {reason!r}")
        super().__init__(detail)
        self.reason = reason


#: pydantic error types that mean "a value outside its allowed range".
_RANGE_ERRORS: Final = frozenset(
    {
        "greater_than",
        "greater_than_equal",
        "less_than",
        "less_than_equal",
        "enum",
        "too_long",
        "too_short",
        "string_too_long",
        "string_too_short",
    }
)


def reason_of(exc: Exception) -> str:
    """Map an exception raised while validating a message to a decode reason.

    ``DecodeError``/``MessageValueError`` carry their own reason. A pydantic
    ``ValidationError`` is mapped through its first error: a wrapped ``MessageValueError``
    gives its reason, bounds and enum errors give ``"out_of_range"``, a non-finite float
    ``"non_finite"``, anything else (missing or extra keys, wrong types) ``"undecodable"``.
    """
    reason = getattr(exc, "reason", None)
    if reason in DECODE_REASONS:
        return reason
    errors = getattr(exc, "errors", None)
    if not callable(errors):
        return "undecodable"
    try:
        first = errors()[0]
    except Exception:
        return "undecodable"
    inner = (first.get("ctx") or {}).get("error")
    if isinstance(inner, MessageValueError):
        return inner.reason
    if first.get("type") == "finite_number":
        return "non_finite"
    if first.get("type") in _RANGE_ERRORS:
        return "out_of_range"
    return "undecodable"


# --- Sanity bounds ------------------------------------------------------------------------


class SanityLimits(BaseModel):
    """Largest accepted absolute value of each physical quantity (all bounds inclusive)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    joint_position_rad: float = Field(100.0, gt=0)
    joint_velocity_rad_per_s: float = Field(1.0e3, gt=0)
    joint_torque_n_m: float = Field(1.0e4, gt=0)
    force_n: float = Field(1.0e5, gt=0)
    torque_n_m: float = Field(1.0e4, gt=0)
    position_m: float = Field(100.0, gt=0)
    linear_velocity_m_per_s: float = Field(100.0, gt=0)
    angular_velocity_rad_per_s: float = Field(1.0e3, gt=0)
    energy_j: float = Field(1.0e9, gt=0)
    #: An entry of a TorqueCommand's stiffness or damping factor (K_q = Sᵀ S: 1e4 allows
    #: joint stiffnesses up to ~1e8 N·m/rad).
    impedance_factor: float = Field(1.0e4, gt=0)
    #: Accepted | ‖ε‖ − 1 | of a quaternion (receivers normalise before use).
    unit_quaternion_tolerance: float = Field(UNIT_TOLERANCE, gt=0, lt=0.5)

    def joint_state_bounds(self, dof: int) -> np.ndarray:
        """Bounds of the float block ``[q (dof), qd (dof), force (3), torque (3)]``."""
        cache = _cache_of(self)
        key = ("joint_state", dof)
        bounds = cache.get(key)
        if bounds is None:
            bounds = self._freeze(
                [self.joint_position_rad] * dof
                + [self.joint_velocity_rad_per_s] * dof
                + [self.force_n] * 3
                + [self.torque_n_m] * 3
            )
            cache[key] = bounds
        return bounds

    def torque_command_bounds(self, dof: int, impedance: bool = False) -> np.ndarray:
        """Bounds of the float block ``tau (dof)``, with ``impedance`` followed by
        ``[q_ref (dof), qd_ref (dof), stiffness factor (6 dof), damping factor (6 dof)]``."""
        cache = _cache_of(self)
        key = ("torque_command", dof, impedance)
        bounds = cache.get(key)
        if bounds is None:
            values = [self.joint_torque_n_m] * dof
            if impedance:
                values += ([self.joint_position_rad] * dof + [self.joint_velocity_rad_per_s] * dof
                           + [self.impedance_factor] * (12 * dof))
            bounds = self._freeze(values)
            cache[key] = bounds
        return bounds

    def peer_pose_bounds(self) -> np.ndarray:
        """Bounds of the float block ``[position, eps, v, w, force, torque, energy]`` (20 values).

        The quaternion's components are bounded by ``1 + tolerance`` here; its norm is
        checked separately.
        """
        cache = _cache_of(self)
        bounds = cache.get("peer_pose")
        if bounds is None:
            bounds = self._freeze(
                [self.position_m] * 3
                + [1.0 + self.unit_quaternion_tolerance] * 4
                + [self.linear_velocity_m_per_s] * 3
                + [self.angular_velocity_rad_per_s] * 3
                + [self.force_n] * 3
                + [self.torque_n_m] * 3
                + [self.energy_j]
            )
            cache["peer_pose"] = bounds
        return bounds

    @staticmethod
    def _freeze(values: list[float]) -> np.ndarray:
        arr = np.array(values, dtype=np.float64)
        arr.flags.writeable = False
        return arr


#: id(limits) -> (limits, {key: bounds vector}). Holding ``limits`` keeps its id unique.
#: (A pydantic private attribute would do, but costs ~1.5 µs per access on the hot path.)
_BOUNDS_CACHE: dict[int, tuple[SanityLimits, dict]] = {}


def _cache_of(limits: SanityLimits) -> dict:
    entry = _BOUNDS_CACHE.get(id(limits))
    if entry is None or entry[0] is not limits:
        entry = (limits, {})
        _BOUNDS_CACHE[id(limits)] = entry
    return entry[1]


#: The bounds used when a caller passes none.
DEFAULT_LIMITS = SanityLimits()

# --- Value checks -------------------------------------------------------------------------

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


def check_energy(energy_in_j: float) -> None:
    """A cumulative energy is never negative (finiteness and the bound are checked before)."""
    if not energy_in_j >= 0.0:
        raise MessageValueError("out_of_range", f"energy_in_j = {energy_in_j!r} (must be >= 0)")


def check_echo(echo_seq: int, echo_stamp_ns: int) -> None:
    """``echo_seq == 0`` (nothing echoed yet) requires ``echo_stamp_ns == 0``."""
    if echo_seq == 0 and echo_stamp_ns != 0:
        raise MessageValueError("out_of_range", "echo_stamp_ns must be 0 when echo_seq is 0")
