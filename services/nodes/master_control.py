"""The master controller node: safety machine, (re-)indexing and eq. (36a) with preload."""

from __future__ import annotations

from collections import deque

import numpy as np

from services.nodes.samples import ControllerOutput, PoseSample
from teleop_core import euler_params as ep
from teleop_core.control import MasterController
from teleop_core.mapping import pose_distance
from teleop_core.safety.state_machine import SafetyMachine
from teleop_core.safety.states import SafetyState

__all__ = ["MasterControlNode"]

_ZERO6 = np.zeros(6)
_COUPLED = (SafetyState.ENGAGED, SafetyState.FADE, SafetyState.CLUTCH)


class MasterControlNode:
    """``step(tick, q, qd, peer)`` once a tick; ``peer`` is the latest slave sample or None.

    While not ENGAGED the node tells the machine how far its mapped pose (common frame) has
    moved since the slave may last have heard it (``moved_*``,
    :func:`teleop_core.mapping.pose_distance`): from where it was ``stale_ticks`` + 1 ENGAGED
    ticks before it left ENGAGED, since a slave that went stale last heard it then. A short
    outage keeps the mapping, a longer one re-indexes it; the machine's ``index`` flag also
    asks for a re-index every tick while an indexed engagement is not confirmed yet.
    """

    def __init__(self, controller: MasterController, safety: SafetyMachine) -> None:
        self.controller = controller
        self.safety = safety
        self._own = None  # this side's mapped pose of the last tick
        # ... of the last stale_ticks + 2 ENGAGED ticks: the oldest is where the master was
        # when the slave may have received its last pose before an outage
        self._engaged = deque(maxlen=safety.config.stale_ticks + 2)

    def step(self, tick: int, q, qd, peer: PoseSample | None, clutch: bool = False
             ) -> ControllerOutput:
        """``clutch``: the operator holds the device's clutch button (CLUTCH state: the
        coupling fades out, the slave holds; at release the mapping is re-indexed)."""
        age = None if peer is None else tick - peer.tick
        moved = (np.inf, np.inf)
        if self.safety.state != SafetyState.ENGAGED and self._engaged:
            anchor = self._engaged[0]
            moved = pose_distance(anchor.position_m, anchor.eps,
                                  self._own.position_m, self._own.eps)
        decision = self.safety.update(age, None if peer is None else peer.state,
                                      clutch=clutch, moved_m=moved[0], moved_eps=moved[1])
        if decision.index and peer is not None:
            self._index(q, peer)
        coupled = peer is not None and decision.state in _COUPLED
        ctl = self.controller.step(
            q, qd, peer.pose if coupled else None, gain_scale=decision.gain_scale,
            peer_energy_j=0.0 if peer is None else peer.energy_in_j,
            peer_wrench=None if peer is None else peer.wrench,
        )
        self._own = ctl.own
        if decision.state == SafetyState.ENGAGED:
            if decision.index:
                self._engaged.clear()  # another mapping: earlier poses mean nothing
            self._engaged.append(ctl.own)
        echo = -1 if peer is None else peer.tick
        energy = 0.0 if ctl.passivity is None else ctl.passivity.energy_in_j
        out = PoseSample(tick, ctl.own, _ZERO6, decision.state, echo, energy)
        return ControllerOutput(tick, ctl.tau, out, ctl, decision)

    def _index(self, q, peer: PoseSample) -> None:
        """Re-index the workspace mapping so that this master pose maps onto the slave's."""
        T_slave = np.eye(4)
        T_slave[:3, :3] = ep.to_matrix(peer.pose.eps)
        T_slave[:3, 3] = peer.pose.position_m
        mapping = self.controller.mapping
        self.controller.mapping = mapping.indexed(self.controller.model.fk(q), T_slave)
