"""The states of the per-side safety state machine, as carried on the wire.

The state machine itself lives with the safety logic; this file only fixes the names and the
byte values every message uses (``PeerPose.state``, ``Status.state``), so that both sides and
any third-party client agree on them. Values are part of the protocol: never renumber.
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
