"""The slave controller node: safety machine (HOLD), gravity from its own model, eq. (36b)."""

from __future__ import annotations

import math

import numpy as np

from services.nodes.samples import ControllerOutput, PoseSample
from teleop_core.control import SlaveController
from teleop_core.control.joint_impedance import task_impedance
from teleop_core.safety.equilibrium import equilibrium_error
from teleop_core.safety.state_machine import SafetyMachine
from teleop_core.safety.states import SafetyState

__all__ = ["SlaveControlNode"]


class SlaveControlNode:
    """``step(tick, q, qd, wrench, peer)`` once a tick; ``gravity(q)`` gives τ_s,grav.

    Outside ENGAGED the slave holds the configuration it had when it left ENGAGED (joint PD
    of the safety config); during the engagement ramp the hold torque fades out as the
    coupling fades in. In ESTOP only gravity compensation and joint damping act (a real arm
    would also close its brakes).

    While holding, the machine is told how far the coupling error e = [Δx; δε̂] (eqs. 15,
    36b) is from the error the contact wrench of the last ENGAGED tick held in equilibrium
    (:func:`teleop_core.safety.equilibrium.equilibrium_error`, eq. 31): in contact that is
    the push (a master that kept its mapping brings it back), in free space zero, so a
    tracking lag at the HOLD is never taken for a push.
    """

    def __init__(self, controller: SlaveController, safety: SafetyMachine, dynamics) -> None:
        self.controller = controller
        self.safety = safety
        self.dynamics = dynamics
        self._q_hold: np.ndarray | None = None
        self._hold_gains = (np.zeros(controller.model.dof), np.zeros(controller.model.dof))
        self._last_error = (math.inf, math.inf)
        self._e = None  # the coupling error of the last tick
        self._engaged = None  # (wrench, W) of the last ENGAGED tick
        self._e_eq = None  # the error its wrench held (computed once per HOLD)

    def step(self, tick: int, q, qd, wrench, peer: PoseSample | None) -> ControllerOutput:
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        age = None if peer is None else tick - peer.tick
        state = None if peer is None else peer.state
        held = (math.inf, math.inf)
        if self._engaged is not None and self.safety.state != SafetyState.ENGAGED:
            if self._e_eq is None:
                self._e_eq = equilibrium_error(*self._engaged, self.controller.kp)
            d = self._e - self._e_eq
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
                self._engaged, self._e_eq = (np.array(wrench, dtype=float), ctl.error.W), None
        echo = -1 if peer is None else peer.tick
        energy = 0.0 if ctl.passivity is None else ctl.passivity.energy_in_j
        out = PoseSample(
            tick, ctl.own, np.asarray(wrench, dtype=float), decision.state, echo, energy
        )
        return ControllerOutput(tick, ctl.tau, out, ctl, decision, self._impedance(ctl, q, qd, g))

    def _impedance(self, ctl, q, qd, gain_scale: float):
        """The coupling's linearisation about this tick's state, for the hardware to hold the
        torque against its own fresh state (teleop_core.control.joint_impedance); None where
        the law is not that smooth stiffness: no coupling, a limit active, the passivity
        layer or virtual walls on."""
        c = self.controller
        if (ctl.J_eps is None or ctl.limits_active or ctl.passivity is not None
                or c.zones is not None):
            return None
        return task_impedance(ctl.J_eps, c.kp, c.kv, gain_scale, q, qd)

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
