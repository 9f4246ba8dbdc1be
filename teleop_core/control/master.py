"""The master's controller: eq. (36a) in the common frame, then the preload function (Fig. 4).

τ_m = J_mᵀ (K_pm e + K_vm ė + k_f F_s) + τ_m,grav with τ_m,grav ≡ 0 (the Kraft is
counterbalanced), followed by the PLF that compensates the joints' deadband, the limits, and
a zero torque on the unactuated wrist roll. ``k_f F_s`` is the optional force/torque-sensor
feedback of Fig. 6a (dashed line; off by default, ``k_f = 0``): the force the environment
exerts on the slave's tool, measured by its wrist sensor, reflected onto the master (force
only; moments are not fed back).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from teleop_core._types import ArrayLike
from teleop_core.control.laws import master_torque
from teleop_core.control.pose import PoseTwist
from teleop_core.control.side import ControlTick, SideController
from teleop_core.control.steps import force_feedback
from teleop_core.control.virtual_walls import wall_force
from teleop_core.friction import PreloadFunction

__all__ = ["MasterController"]


class MasterController(SideController):
    """``step(q, qd, peer)`` → :class:`ControlTick`; ``peer`` is the slave's latest pose."""

    sign = 1.0

    def __init__(self, *args: Any, preload: PreloadFunction | None = None,
                 force_feedback_gain: float = 0.0, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.preload = preload
        if not (np.isfinite(force_feedback_gain) and force_feedback_gain >= 0.0):
            raise ValueError(f"force_feedback_gain: must be >= 0, got {force_feedback_gain}")
        self.force_feedback_gain = float(force_feedback_gain)

    def step(self, q: ArrayLike, qd: ArrayLike, peer: PoseTwist | None, gain_scale: float = 1.0,
             peer_energy_j: float = 0.0, peer_wrench: ArrayLike | None = None) -> ControlTick:
        """One tick. Without a peer (or with ``gain_scale == 0``) the master is left free.
        ``peer_energy_j`` is the slave's ``E_in`` for the passivity layer (if enabled),
        ``peer_wrench`` the slave's measured wrench for the force feedback (if enabled)."""
        qd = np.asarray(qd, dtype=float)
        _, own, J = self.own_state(q, qd)
        if peer is None or gain_scale == 0.0:
            self._passivity_idle()
            err = None if peer is None else self.coupling(own, peer)
            return self._finish(np.zeros(self.model.dof), qd, own, err, np.zeros(6), [])
        err = self.coupling(own, peer)
        feedback = None
        if self.force_feedback_gain > 0.0 and peer_wrench is not None:
            feedback = force_feedback(self.force_feedback_gain, peer_wrench)
        w, G, w_active = self.shaped_wrench(own, err, gain_scale, peer_energy_j, feedback)
        tau = master_torque(J, G, w)  # eq. (36a), τ_m,grav ≡ 0
        if self.zones is not None:  # the virtual walls the operator feels
            f_wall = wall_force(self.zones, own.position_m, own.linear_m_per_s)
            tau = tau + gain_scale * (J[:3].T @ f_wall)
        if self.preload is not None:
            tau = self.preload.apply_unchecked(tau)
        return self._finish(tau, qd, own, err, w, ["wrench"] if w_active else [])
