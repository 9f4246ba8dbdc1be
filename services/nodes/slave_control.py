"""The slave controller node: safety machine (HOLD), gravity from its own model, eq. (36b)."""

from __future__ import annotations

import math

import numpy as np

from services.nodes.samples import ControllerOutput, PoseSample
from teleop_core.control import SlaveController
from teleop_core.messages import SafetyState
from teleop_core.safety.state_machine import SafetyMachine

__all__ = ["SlaveControlNode"]


class SlaveControlNode:
    """``step(tick, q, qd, wrench, peer)`` once a tick; ``gravity(q)`` gives τ_s,grav.

    Outside ENGAGED the slave holds the configuration it had when it left ENGAGED (joint PD
    of the safety config); during the engagement ramp the hold torque fades out as the
    coupling fades in. In ESTOP only gravity compensation and joint damping act (a real arm
    would also close its brakes).

    The coupling error e = [Δx; δε̂] (eqs. 15, 36b) of the last ENGAGED tick is kept as
    ``e_hold``; while holding, the machine is told |e − e_hold| (position and δε̂ parts), so
    that it may re-engage on a master that kept its mapping (in contact e is the push, not
    zero) as well as on one that re-indexed (e ≈ 0).
    """

    def __init__(self, controller: SlaveController, safety: SafetyMachine, dynamics) -> None:
        self.controller = controller
        self.safety = safety
        self.dynamics = dynamics
        self._q_hold: np.ndarray | None = None
        self._hold_gains = (np.zeros(controller.model.dof), np.zeros(controller.model.dof))
        self._last_error = (math.inf, math.inf)
        self._e = None  # the coupling error of the last tick
        self._e_hold = None  # ... of the last ENGAGED tick

    def step(self, tick: int, q, qd, wrench, peer: PoseSample | None) -> ControllerOutput:
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        age = None if peer is None else tick - peer.tick
        state = None if peer is None else peer.state
        held = (math.inf, math.inf)
        if self._e_hold is not None and self.safety.state != SafetyState.ENGAGED:
            d = self._e - self._e_hold
            held = (float(np.sqrt(d[:3] @ d[:3])), float(np.sqrt(d[3:] @ d[3:])))
        decision = self.safety.update(age, state, *self._last_error,
                                      held_error_m=held[0], held_error_eps=held[1])
        g = decision.gain_scale
        if decision.state != SafetyState.ENGAGED and self._q_hold is None:
            self._capture_hold(q)
        tau_extra = self._hold(q, qd, 1.0 - g, decision.state)
        if decision.state == SafetyState.ENGAGED and g >= 1.0:
            self._q_hold = None
        ctl = self.controller.step(
            q, qd, None if peer is None else peer.pose, self.dynamics.torque(q), g, tau_extra,
            0.0 if peer is None else peer.energy_in_j,
        )
        if ctl.error is not None:
            e = self._e = ctl.error.e
            self._last_error = (float(np.sqrt(e[:3] @ e[:3])), float(np.sqrt(e[3:] @ e[3:])))
            if decision.state == SafetyState.ENGAGED:
                self._e_hold = e
        echo = -1 if peer is None else peer.tick
        energy = 0.0 if ctl.passivity is None else ctl.passivity.energy_in_j
        out = PoseSample(
            tick, ctl.own, np.asarray(wrench, dtype=float), decision.state, echo, energy
        )
        return ControllerOutput(tick, ctl.tau, out, ctl, decision)

    def _capture_hold(self, q: np.ndarray) -> None:
        """Hold here, with a joint impedance scaled by the inertia (see SafetyConfig)."""
        cfg = self.safety.config
        m = np.diag(self.dynamics.mass_matrix(q))
        w = cfg.hold_bandwidth_rad_per_s
        self._q_hold = q.copy()
        self._hold_gains = (w * w * m, 2.0 * cfg.hold_damping_ratio * w * m)

    def _hold(self, q, qd, weight: float, state: SafetyState):
        stiffness, damping = self._hold_gains
        if state == SafetyState.ESTOP:
            return -damping * qd
        if weight <= 0.0 or self._q_hold is None:
            return None
        return weight * self.controller.hold_torque(q, qd, self._q_hold, stiffness, damping)
