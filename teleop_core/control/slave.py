"""The slave's controller: eq. (36b) with the redundancy torque of eq. (28) and gravity.

τ_s = −J_sᵀ (K_ps e + K_vs ė) + τ_s,grav + τ_red,
τ_red = J_elbᵀ K_pselb (x_elb,des − x_elb) − k_damp q̇_s.

The slave's common frame is its own base frame (identity mapping). ``τ_s,grav`` is an input:
it comes from the slave's own dynamic model (a real controller's gravity model), which is
outside teleop_core.
"""

from __future__ import annotations

import numpy as np

from teleop_core._types import ArrayLike, FloatArray
from teleop_core.control.gains import CouplingGains
from teleop_core.control.laws import redundancy_torque, slave_torque
from teleop_core.control.pose import Orientation, PoseTwist, coupling_error
from teleop_core.control.side import ControlTick, LimitsConfig, SideController
from teleop_core.control.virtual_walls import constrained_target, wall_force
from teleop_core.kinematics.chain import ChainData, ChainModel, elbow_jacobian

__all__ = ["SlaveController"]


class SlaveController(SideController):
    """``step(q, qd, peer, tau_grav)`` → :class:`ControlTick`; ``peer`` is the mapped master."""

    sign = -1.0

    def __init__(
        self,
        model: ChainModel,
        gains: CouplingGains,
        elbow_target_m: ArrayLike | None = None,
        limits: LimitsConfig | None = None,
        orientation: Orientation = coupling_error,
    ) -> None:
        super().__init__(model, gains.slave, None, limits, orientation)
        self.k_elb = gains.k_elb
        self.k_damp = gains.joint_damping_nm_s_per_rad
        self.elbow_target_m = None if elbow_target_m is None else np.asarray(elbow_target_m)

    def redundancy(self, data: ChainData, qd: FloatArray) -> np.ndarray:
        """τ_red of eq. (28) at the current configuration."""
        k = self.model.elbow_joint
        if k is None or self.elbow_target_m is None:
            return -self.k_damp * qd
        x_elb = data.p_base_joint[k]
        J_elb = elbow_jacobian(data, k)
        return redundancy_torque(J_elb, self.k_elb, self.elbow_target_m, x_elb, self.k_damp, qd)

    def hold_torque(self, q: FloatArray, qd: FloatArray, q_hold: FloatArray,
                    stiffness: FloatArray | float, damping: FloatArray | float) -> FloatArray:
        """Joint-space hold used by the safety machine: ``K (q_hold − q) − D q̇`` (per joint)."""
        return stiffness * (q_hold - q) - damping * qd

    def step(
        self,
        q: ArrayLike,
        qd: ArrayLike,
        peer: PoseTwist | None,
        tau_grav: FloatArray | None = None,
        gain_scale: float = 1.0,
        tau_extra: FloatArray | None = None,
        peer_energy_j: float = 0.0,
    ) -> ControlTick:
        """One tick: ``τ_grav + τ_red + gain_scale · τ_coupling + τ_extra``, then the limits.

        Without a peer only gravity, the redundancy/damping torque and ``tau_extra`` (the
        safety machine's hold torque) act; the coupling error is still reported when a peer
        pose is given, even at ``gain_scale == 0``. ``peer_energy_j`` is the master's ``E_in``
        for the passivity layer (if enabled).
        """
        qd = np.asarray(qd, dtype=float)
        data, own, J = self.own_state(q, qd)
        tau = self.redundancy(data, qd)
        if tau_grav is not None:
            tau = tau + tau_grav
        if tau_extra is not None:
            tau = tau + tau_extra
        if self.zones is not None:  # never follow the master into a forbidden zone
            tau = tau + J[:3].T @ wall_force(self.zones, own.position_m, own.linear_m_per_s)
            if peer is not None:
                peer, _ = constrained_target(self.zones, peer)
        if peer is None or gain_scale == 0.0:
            self._passivity_idle()
            err = None if peer is None else self.coupling(own, peer)
            return self._finish(tau, qd, own, err, np.zeros(6), [])
        err = self.coupling(own, peer)
        w, G, w_active = self.shaped_wrench(own, err, gain_scale, peer_energy_j)
        tau = slave_torque(J, G, w, tau)  # eq. (36b): τ_red + τ_grav (+ τ_extra) − J_sᵀ w
        J_eps = np.concatenate((J[:3], G @ J[3:]))  # the error's Jacobian (eq. 36b)
        return self._finish(tau, qd, own, err, w, ["wrench"] if w_active else [],
                            J_eps)
