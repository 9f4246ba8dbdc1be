"""One side's controller per tick: own kinematics, coupling law, limits (eqs. 36a/36b, 28).

:class:`SideController` holds what both sides share (the arm model, the workspace mapping,
the gains of this side, the limits); :class:`MasterController` and :class:`SlaveController`
differ only in the law and in what follows it (the master's preload function, the slave's
redundancy and gravity torques). A tick computes FK and the Jacobian once
(:meth:`ChainModel.compute`), maps them into the common frame, forms ``e`` and ``ė`` against
the peer's latest pose (eqs. 15, 45), computes ``w = K_p e + K_v ė`` and passes it through
the steps of :mod:`teleop_core.control.steps` (:meth:`SideController.shaped_wrench`), applies
the side's law (:func:`~teleop_core.control.laws.master_torque`, eq. 36a, or
:func:`~teleop_core.control.laws.slave_torque`, eq. 36b), and ends with the joint-space limits
of :mod:`teleop_core.safety.limits` (:meth:`SideController._finish`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PositiveFloat

from teleop_core._types import ArrayLike, FloatArray
from teleop_core.control.gains import CartesianGains
from teleop_core.control.laws import cartesian_wrench
from teleop_core.control.passivity import PassivityConfig, PassivityLayer, PassivityStep
from teleop_core.control.pose import CouplingError, Orientation, PoseTwist, coupling_error
from teleop_core.control.steps import add_force_feedback, passivity_step, scale_wrench
from teleop_core.kinematics.chain import ChainData, ChainModel
from teleop_core.mapping import WorkspaceMapping
from teleop_core.safety.limits import TorqueLimit, VelocityLimit, WrenchLimit

__all__ = ["ControlTick", "LimitsConfig", "SideController"]


class LimitsConfig(BaseModel):
    """Limits applied after the law: Cartesian wrench, joint velocity, joint torque."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    max_force_n: PositiveFloat = 60.0
    max_orientation_torque_nm: PositiveFloat = 20.0
    velocity_limit_scale: PositiveFloat = 1.0
    velocity_damping_nm_s_per_rad: float = Field(default=0.5, ge=0.0)


@dataclass(frozen=True)
class ControlTick:
    """What one side computed this tick (all arrays in the common frame where Cartesian)."""

    tau: np.ndarray
    tau_law: np.ndarray
    own: PoseTwist
    error: CouplingError | None
    wrench: np.ndarray
    limits_active: tuple[str, ...]
    passivity: PassivityStep | None = None
    #: The coupling error's Jacobian J_ε = diag(I, G) J (6, n) at this tick's q, when the
    #: coupling acted (the slave's: :mod:`teleop_core.control.joint_impedance`).
    J_eps: np.ndarray | None = None


class SideController:
    """Shared part of both controllers. ``gains`` are this side's (K_pm/K_vm or K_ps/K_vs)."""

    #: +1 for the master (eq. 36a), −1 for the slave (eq. 36b).
    sign: float = 1.0

    def __init__(
        self,
        model: ChainModel,
        gains: CartesianGains,
        mapping: WorkspaceMapping | None = None,
        limits: LimitsConfig | None = None,
        orientation: Orientation = coupling_error,
    ) -> None:
        limits = limits or LimitsConfig()
        self.orientation = orientation
        self.model = model
        self.mapping = mapping or WorkspaceMapping()
        self.kp, self.kv = gains.kp, gains.kv
        self._actuated = model.actuated.astype(float)
        self._torque_limit = TorqueLimit(model.effort_limit_nm * self._actuated)
        self._wrench_limit = WrenchLimit(limits.max_force_n, limits.max_orientation_torque_nm)
        v_max = limits.velocity_limit_scale * np.array(
            [j.velocity_limit_rad_per_s for j in model.joints]
        )
        self._velocity_limit = VelocityLimit(v_max, limits.velocity_damping_nm_s_per_rad)
        #: The passivity layer of this side (:meth:`enable_passivity`), None when off.
        self.passivity: PassivityLayer | None = None
        #: Forbidden zones with this side's gains (teleop_core.control.virtual_walls).
        self.zones = None

    def enable_passivity(self, config: PassivityConfig, period_s: float,
                         power_scale: float) -> None:
        """Put a passivity observer/controller on this side's port (docs/passivity.md)."""
        kp = self.kp
        weight = float(np.mean(kp[3:]) / np.mean(kp[:3]))
        self.passivity = PassivityLayer(config, period_s, power_scale, weight)

    def own_state(self, q: ArrayLike, qd: ArrayLike) -> tuple[ChainData, PoseTwist, np.ndarray]:
        """Kinematics at ``q``, the tool's pose/twist and Jacobian in the common frame."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.model.dof,):
            raise ValueError(f"q: expected shape ({self.model.dof},), got {q.shape}")
        data = self.model.compute_unchecked(q)
        own, J = self.mapping.map_state(data.T_base_tool, data.J_base, qd)
        return data, own, J

    def coupling(self, own: PoseTwist, peer: PoseTwist) -> CouplingError:
        """``e`` and ``ė`` from the master's to the slave's pose (eqs. 15, 45)."""
        master, slave = (own, peer) if self.sign > 0 else (peer, own)
        return self.orientation(master, slave)

    def shaped_wrench(self, own: PoseTwist, err: CouplingError, gain_scale: float,
                      peer_energy_j: float, feedback: FloatArray | None = None,
                      ) -> tuple[FloatArray, FloatArray, bool]:
        """The law's generalized force ``w = K_p e + K_v ė`` (eqs. 36a/b,
        :func:`~teleop_core.control.laws.cartesian_wrench`) through the later steps of
        :mod:`teleop_core.control.steps`, in order: the gain ramp, the force feedback
        (``feedback``, the master's), the wrench limit, the passivity controller if enabled.

        Returns ``(w, G, wrench_limit_active)``: ``G`` is this side's rate matrix of the
        orientation error, for ``J_ε = diag(I, G) J`` in :func:`~teleop_core.control.laws.
        master_torque` / :func:`~teleop_core.control.laws.slave_torque`.
        """
        w = cartesian_wrench(self.kp, self.kv, err.e, err.e_dot)
        w = scale_wrench(w, gain_scale)
        if feedback is not None:
            w = add_force_feedback(w, feedback, self.sign, gain_scale)
        w, w_active = self._wrench_limit.apply(w)
        G = err.G_m if self.sign > 0 else err.G_s
        if self.passivity is not None:
            w = passivity_step(self.passivity, w, self.sign, own, G, peer_energy_j)
        return w, G, w_active

    def _passivity_idle(self) -> None:
        """No coupling this tick: the port carries no power (the observer still reports)."""
        if self.passivity is not None:
            self.passivity.idle()

    def _finish(self, tau_law: FloatArray, qd: FloatArray, own: PoseTwist,
                err: CouplingError | None, wrench: FloatArray, active: list[str],
                J_eps: np.ndarray | None = None) -> ControlTick:
        tau, v_active = self._velocity_limit.apply(tau_law, qd)
        if v_active:
            active.append("velocity")
        tau, t_active = self._torque_limit.apply(tau * self._actuated)
        if t_active:
            active.append("torque")
        pc = None if self.passivity is None else self.passivity.last
        return ControlTick(tau, tau_law, own, err, wrench, tuple(active), pc, J_eps)
