"""Simulated friction of the Kraft master: the drive deadband of Fig. 3 and joint friction.

The paper measured the *torque versus applied signal* of each actuated Kraft joint (Fig. 3)
and found about 10% deadband of the command range; the preload function (Fig. 4) is the
inverse of exactly that characteristic. Two effects are modelled, both configurable per joint:

* **Drive deadband** (``actuator_deadband_fraction``, default 10% of the effort limit): the
  torque the drive delivers is ``Deadband(τ_cmd)`` — zero for ``|τ_cmd| ≤ w``, ``τ_cmd ∓ w``
  beyond. This is the Fig. 3 measurement, and what the controller's PLF compensates.
* **Joint friction** (``stiction_fraction``, default 0, see docs/simulation.md): stiction +
  Coulomb (+ viscous) in the joint itself, which also resists the operator backdriving the
  arm. Its static level is
  ``stiction_fraction × effort limit``, the sliding level ``kinetic_ratio`` times that.

A torque command below ``w`` plus the stiction does not move a joint at rest. Setting
``actuator_deadband_fraction = 0`` and ``stiction_fraction = 0.10`` gives the other reading
of Fig. 3 (all of the deadband as joint stiction); docs/simulation.md compares the two.

Physically it is pybullet's velocity motor with ``targetVelocity = 0`` and a maximum force
equal to the friction level (the standard dry-friction trick): the constraint solver applies
whatever torque up to that level keeps the joint still, so sticking is exact and
unconditionally stable (no switching on the sign of a velocity). Each physics step the level
is the static one if ``|q̇| < stick_velocity_rad_per_s`` and the Coulomb one otherwise.

This module is the *simulated plant*; ``teleop_core.friction`` holds the controller's model
of it (the preload function that compensates the deadband).
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

__all__ = ["FrictionConfig", "JointFriction"]


class FrictionConfig(BaseModel):
    """Joint friction of the master (all torques N·m, per joint where a tuple)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    enabled: bool = True
    #: Drive deadband half-width as a fraction of the effort limit (Fig. 3: ~10%).
    actuator_deadband_fraction: float = Field(0.10, ge=0.0, lt=1.0)
    #: Per-joint override of the drive deadband (length dof); None: use the fraction.
    actuator_deadband_nm: tuple[float, ...] | None = None
    #: Static joint friction of an actuated joint as a fraction of its effort limit.
    stiction_fraction: float = Field(0.0, ge=0.0, lt=1.0)
    #: Per-joint override of the static friction (length dof); None: use stiction_fraction.
    static_nm: tuple[float, ...] | None = None
    #: Sliding (Coulomb) friction / static friction.
    kinetic_ratio: float = Field(0.8, gt=0.0, le=1.0)
    #: Static friction of joints without a motor (the Kraft's wrist roll).
    unactuated_static_nm: float = Field(0.005, ge=0.0)
    #: Viscous friction b in τ = −b q̇ (N·m·s/rad), the same on every joint.
    viscous_nm_s_per_rad: float = Field(0.0, ge=0.0)
    #: Below this joint speed a joint sticks (friction level = static), above it slides.
    stick_velocity_rad_per_s: float = Field(0.01, gt=0.0)


class JointFriction:
    """Friction levels of one arm from a :class:`FrictionConfig` and its joint description."""

    def __init__(self, config: FrictionConfig, effort_limit_nm, actuated) -> None:
        effort = np.asarray(effort_limit_nm, dtype=np.float64)
        act = np.asarray(actuated, dtype=bool)
        n = effort.shape[0]
        if config.static_nm is not None:
            if len(config.static_nm) != n:
                raise ValueError(f"static_nm: expected {n} values, got {len(config.static_nm)}")
            static = np.array(config.static_nm, dtype=np.float64)
            if np.any(static < 0.0):
                raise ValueError("static_nm: friction levels must be >= 0")
        else:
            static = np.where(act, config.stiction_fraction * effort, config.unactuated_static_nm)
        deadband = np.where(act, config.actuator_deadband_fraction * effort, 0.0)
        if config.actuator_deadband_nm is not None:
            if len(config.actuator_deadband_nm) != n:
                raise ValueError(
                    f"actuator_deadband_nm: expected {n} values, got "
                    f"{len(config.actuator_deadband_nm)}"
                )
            deadband = np.array(config.actuator_deadband_nm, dtype=np.float64)
            if np.any(deadband < 0.0):
                raise ValueError("actuator_deadband_nm: widths must be >= 0")
        if not config.enabled:
            static = np.zeros(n)
            deadband = np.zeros(n)
        self._deadband = deadband
        self.config = config
        self._static = static
        self._kinetic = config.kinetic_ratio * static
        self._viscous = config.viscous_nm_s_per_rad if config.enabled else 0.0

    @property
    def deadband_nm(self) -> np.ndarray:
        """(dof,) drive deadband half-width of each joint (N·m), Fig. 3."""
        return self._deadband.copy()

    def drive_output(self, tau_cmd: np.ndarray) -> np.ndarray:
        """Torque the drives deliver for command ``tau_cmd``: the deadband of Fig. 3."""
        w = self._deadband
        return np.sign(tau_cmd) * np.maximum(np.abs(tau_cmd) - w, 0.0)

    @property
    def static_nm(self) -> np.ndarray:
        """(dof,) breakaway torque: the deadband half-width of each joint (N·m)."""
        return self._static.copy()

    @property
    def kinetic_nm(self) -> np.ndarray:
        """(dof,) sliding (Coulomb) friction torque (N·m)."""
        return self._kinetic.copy()

    def motor_forces(self, qd: np.ndarray) -> np.ndarray:
        """Maximum force of the zero-velocity motor of each joint for this physics step."""
        sticking = np.abs(qd) < self.config.stick_velocity_rad_per_s
        return np.where(sticking, self._static, self._kinetic)

    def viscous_torque(self, qd: np.ndarray) -> np.ndarray:
        """Viscous part ``−b q̇`` (N·m), applied as a joint torque."""
        return -self._viscous * qd
