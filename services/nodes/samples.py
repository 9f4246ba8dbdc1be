"""Plain values exchanged between nodes (the content of the wire messages, without headers)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from teleop_core.control import ControlTick, PoseTwist
from teleop_core.control.joint_impedance import JointImpedance
from teleop_core.safety.state_machine import SafetyDecision
from teleop_core.safety.states import SafetyState

__all__ = ["ControllerOutput", "PoseSample"]


@dataclass(frozen=True)
class PoseSample:
    """One side's tool pose for its peer (a ``PeerPose`` without the header).

    ``tick`` is the sender's tick; ``echo_tick`` the tick of the peer sample the sender used
    (−1 if none): the round trip in ticks is ``tick − echo_tick`` seen from the peer.
    ``energy_in_j`` is the energy that entered the coupling at the sender's port so far (the
    passivity layer's observer, :mod:`teleop_core.control.passivity`; 0 when it is off).
    """

    tick: int
    pose: PoseTwist
    wrench: np.ndarray
    state: SafetyState
    echo_tick: int = -1
    energy_in_j: float = 0.0


@dataclass(frozen=True)
class ControllerOutput:
    """Everything a controller node produced in one tick."""

    tick: int
    tau: np.ndarray
    pose_out: PoseSample
    control: ControlTick
    decision: SafetyDecision
    #: The law's linearisation for the hardware to hold the torque with (None: a plain
    #: torque; teleop_core.control.joint_impedance).
    impedance: JointImpedance | None = None
