"""Sanity bounds a decoded value must respect: garbage detection, not safety limits.

These bounds reject values no healthy sender produces (a flipped exponent bit, a diverged
simulation) before they reach a control law. They are deliberately loose; the controllers
apply their own, much tighter, torque, force and velocity limits after every control law.
Receivers may pass their own :class:`SanityLimits` to :func:`~teleop_core.messages.decode`.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from teleop_core._validate import UNIT_TOLERANCE

__all__ = ["DEFAULT_LIMITS", "SanityLimits"]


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
