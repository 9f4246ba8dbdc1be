"""The states of the per-side safety state machine (:mod:`teleop_core.safety.state_machine`).

The wire protocol carries them as one byte (``PeerPose.state``, ``Status.state`` of
:mod:`teleop_wire`), so that both sides and any third-party client agree on them: the values
are part of the protocol (docs/protocol.md §6), never renumber.
"""

from __future__ import annotations

import enum

__all__ = ["SafetyState"]


class SafetyState(enum.IntEnum):
    """Safety state of one side (see docs/protocol.md and DESIGN "Safety state machine").

    - ``INIT``: starting up, no torque to the arm yet.
    - ``ALIGNING``: bringing the arms into register before engagement (no force coupling).
    - ``ENGAGED``: the stiffness coupling is active.
    - ``HOLD``: peer stale; the slave holds position with joint damping.
    - ``FADE``: peer stale; the master fades the reflected force to zero over T_fade.
    - ``CLUTCH``: the operator disengaged to re-index the master; coupling suspended.
    - ``ESTOP``: emergency stop, zero torque plus damping, from any state.
    """

    INIT = 0
    ALIGNING = 1
    ENGAGED = 2
    HOLD = 3
    FADE = 4
    CLUTCH = 5
    ESTOP = 6
