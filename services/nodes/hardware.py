"""Hardware nodes: a simulated arm behind the :class:`~sim_hw.interface.ArmHardware` interface,
plus (on the master site) the scripted operator whose hand holds the handle.

The hardware node of a tick: the controller's torque for tick k arrives, the operator's
target for time k·T is set (master site), physics advances one control period, and the state
of tick k+1 is read.
"""

from __future__ import annotations

import numpy as np

from sim_hw.interface import ArmHardware, ArmState
from sim_hw.master_site import KraftMasterSim
from sim_hw.motions import Motion
from teleop_core import euler_params as ep
from teleop_core.mapping import WorkspaceMapping

__all__ = ["ArmNode", "MasterArmNode"]


class ArmNode:
    """Any arm: ``read()`` the state, ``apply(tau)`` for one control period. ``clutch`` is
    the state of the device's clutch button at the last read (only the master has one)."""

    clutch = False

    def __init__(self, arm: ArmHardware) -> None:
        self.arm = arm
        self.last_state: ArmState | None = None

    def read(self) -> ArmState:
        self.last_state = self.arm.read()
        return self.last_state

    def apply(self, tau) -> None:
        self.arm.write(tau)
        self.arm.step()


class MasterArmNode(ArmNode):
    """The Kraft with the operator's hand following ``motion`` (targets in the common frame,
    converted into the master's workspace with the *nominal* scale and rotation).

    The script is known in advance, so the hand's target of every tick of the motion is
    worked out once, at construction (the same arithmetic as per tick: the same bits);
    a tick beyond the motion's end is worked out when it comes.
    """

    def __init__(self, arm: KraftMasterSim, motion: Motion, nominal: WorkspaceMapping):
        super().__init__(arm)
        self.motion = motion
        self.nominal = nominal
        p, eps = arm.tool_pose()
        self._home_p = p
        self._home_R = ep.to_matrix(eps)
        self.grip = 0.0
        self.phase = "settle"
        self.target_m = p.copy()
        period = arm.control_period_s
        self._plan = [self._hand(k * period) for k in range(motion.ticks(period) + 1)]

    def _hand(self, t: float) -> tuple:
        """``(target_m, eps or None, grip, phase, clutch)`` of the hand at time ``t``."""
        target = self.motion.target(t)
        d, rv = self.nominal.unmap_offset(target.offset_m, target.rotvec_rad)
        angle = float(np.sqrt(rv @ rv))
        R = self._home_R
        if angle > 0.0:
            R = ep.to_matrix(ep.from_axis_angle(rv, angle)) @ R
        eps = None
        if target.grip > 0.0:
            # Finite by construction, the grip in [0, 1] (the Segment checks it): no per-tick
            # input checks; the quaternion normalised as set_hand_target does.
            eps = ep.from_matrix_unchecked(R)
            eps = eps / float(np.sqrt(eps @ eps))
        return self._home_p + d, eps, float(target.grip), target.phase, target.clutch

    def apply(self, tau) -> None:
        k = self.arm.tick
        plan = self._plan
        target_m, eps, grip, phase, clutch = (
            plan[k] if k < len(plan) else self._hand(k * self.arm.control_period_s))
        self.target_m, self.grip, self.phase = target_m, grip, phase
        # The button as the operator holds it during this period: the next read reports it.
        self.clutch = clutch
        if eps is not None:
            self.arm.set_hand_target_unchecked(target_m, eps, grip)
        else:
            self.arm.release_hand()
        super().apply(tau)
