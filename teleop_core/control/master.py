"""The master's controller: eq. (36a) in the common frame, then the preload function (Fig. 4).

τ_m = J_mᵀ (K_pm e + K_vm ė) + τ_m,grav with τ_m,grav ≡ 0 (the Kraft is counterbalanced),
followed by the PLF that compensates the joints' deadband, the limits, and a zero torque on
the unactuated wrist roll.
"""

from __future__ import annotations

import numpy as np

from teleop_core.control.pose import PoseTwist
from teleop_core.control.side import ControlTick, SideController

__all__ = ["MasterController"]


class MasterController(SideController):
    """``step(q, qd, peer)`` → :class:`ControlTick`; ``peer`` is the slave's latest pose."""

    sign = 1.0

    def __init__(self, *args, preload=None, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.preload = preload

    def step(self, q, qd, peer: PoseTwist | None, gain_scale: float = 1.0) -> ControlTick:
        """One tick. Without a peer (or with ``gain_scale == 0``) the master is left free."""
        qd = np.asarray(qd, dtype=float)
        _, own, J = self.own_state(q, qd)
        if peer is None:
            zero = np.zeros(self.model.dof)
            return self._finish(zero, qd, own, None, np.zeros(6), [])
        err = self.coupling(own, peer)
        if gain_scale == 0.0:
            return self._finish(np.zeros(self.model.dof), qd, own, err, np.zeros(6), [])
        tau, wrench, w_active = self._law(own, J, err, gain_scale)
        if self.preload is not None:
            tau = self.preload.apply_unchecked(tau)
        return self._finish(tau, qd, own, err, wrench, ["wrench"] if w_active else [])
