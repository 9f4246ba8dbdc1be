"""The hardware interface of one arm: what a controller (or a hw service) sees of the robot.

A simulated arm (:class:`~sim_hw.master_site.KraftMasterSim`,
:class:`~sim_hw.slave_site.IiwaSlaveSim`) and a real arm driver implement the same small
interface, so the control loop and the services never know which one they drive:

* :meth:`ArmHardware.read` -> :class:`ArmState` (tick, q, q̇, measured wrench);
* :meth:`ArmHardware.write` the joint torque command for the next control period(s);
* :meth:`ArmHardware.step` advance one control period (real driver: wait for the next cycle);
* :meth:`ArmHardware.reset` go to a configuration at rest (simulation) / re-home (driver).

Torque commands are validated (shape, finite: ``ValueError`` naming ``tau``), commands on
unactuated joints are dropped, and the rest is clipped to the effort limits; every ``write``
that needed clipping increments :attr:`ArmHardware.clipped_ticks`. The command is held
(zero-order hold, like a drive's setpoint) until the next ``write``; ``reset`` zeroes it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from teleop_core._validate import as_array

__all__ = ["ArmHardware", "ArmState"]


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class ArmState:
    """One sample of the arm, taken after control tick ``tick`` (0 right after a reset).

    ``q`` (rad), ``qd`` (rad/s) have shape (dof,); ``wrench`` is ``[F; M]`` (N, N·m) in the
    base frame measured by a wrist force/torque sensor, moments about the tool point, sign
    "exerted by the environment on the tool"; zeros for an arm without a sensor.
    The arrays are read-only copies.
    """

    tick: int
    q: np.ndarray
    qd: np.ndarray
    wrench: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", _frozen(self.q))
        object.__setattr__(self, "qd", _frozen(self.qd))
        object.__setattr__(self, "wrench", _frozen(self.wrench))

    @classmethod
    def of_own(cls, tick: int, q: np.ndarray, qd: np.ndarray, wrench: np.ndarray) -> ArmState:
        """A state of float64 arrays that nothing else holds (an implementation's fresh
        reads): made read-only in place instead of copied."""
        state = object.__new__(cls)
        for name, value in (("tick", tick), ("q", q), ("qd", qd), ("wrench", wrench)):
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
            object.__setattr__(state, name, value)
        return state


class ArmHardware(ABC):
    """Abstract arm: torque in, joint state (and wrist wrench) out, one control period a step.

    Subclasses provide :attr:`effort_limit_nm`, :attr:`actuated`, :attr:`control_period_s`,
    :meth:`read`, :meth:`step` and :meth:`reset`; they apply :attr:`torque_command` (the
    validated, clipped command) during :meth:`step`.
    """

    def __init__(self) -> None:
        self._tau_cmd = np.zeros(self.dof)
        self._clipped_ticks = 0
        self._tick = 0

    @property
    def dof(self) -> int:
        """Number of joints (the length of q, q̇ and τ)."""
        return int(self.effort_limit_nm.shape[0])

    @property
    @abstractmethod
    def effort_limit_nm(self) -> np.ndarray:
        """(dof,) torque limits (N·m); commands are clipped to ±limit."""

    @property
    @abstractmethod
    def actuated(self) -> np.ndarray:
        """(dof,) bool: False for joints without a motor (their commands are ignored)."""

    @property
    @abstractmethod
    def control_period_s(self) -> float:
        """Duration of one :meth:`step` (s)."""

    @property
    def tick(self) -> int:
        """Control ticks since the last reset."""
        return self._tick

    @property
    def clipped_ticks(self) -> int:
        """Number of :meth:`write` calls since the last reset in which a torque was clipped."""
        return self._clipped_ticks

    @property
    def torque_command(self) -> np.ndarray:
        """The torque applied during the next :meth:`step` (after masking and clipping)."""
        return self._tau_cmd.copy()

    def write(self, tau) -> None:
        """Set the joint torque command (N·m) for the next control period(s).

        Raises ``ValueError`` naming ``tau`` if it is not a finite (dof,) array. Entries of
        unactuated joints are set to zero, the rest clipped to ±:attr:`effort_limit_nm`.
        """
        limit = self.effort_limit_nm
        if not (type(tau) is np.ndarray and tau.dtype == np.float64
                and tau.shape == limit.shape and np.isfinite(tau).all()):
            tau = as_array("tau", tau, limit.shape)  # names ``tau`` in the error
        actuated = self.actuated
        if not actuated.all():
            tau = np.where(actuated, tau, 0.0)
        clipped = np.minimum(np.maximum(tau, -limit), limit)  # np.clip, without its wrapper
        if (clipped != tau).any():
            self._clipped_ticks += 1
        self._tau_cmd = clipped

    def _reset_interface(self) -> None:
        """Zero the command, the tick and the clip counter (call from :meth:`reset`)."""
        self._tau_cmd = np.zeros(self.dof)
        self._clipped_ticks = 0
        self._tick = 0

    @abstractmethod
    def read(self) -> ArmState:
        """The state after the last :meth:`step` (or :meth:`reset`)."""

    @abstractmethod
    def step(self) -> None:
        """Apply :attr:`torque_command` for one control period; ``tick`` += 1."""

    @abstractmethod
    def reset(self, q0=None) -> None:
        """Put the arm at rest at ``q0`` (default: its home configuration); tick = 0."""
