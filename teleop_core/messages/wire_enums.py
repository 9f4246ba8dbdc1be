"""Small enumerations carried as single bytes in the hot-path messages.

Values are part of the protocol (docs/protocol.md): never renumber; add new members with new
values and a schema-version bump if old receivers must not see them.
"""

from __future__ import annotations

import enum

__all__ = ["JointStateFlags", "PeerCommand", "TorqueMode"]


class TorqueMode(enum.IntEnum):
    """What the hardware does with a :class:`TorqueCommand`.

    Zero is deliberately not a mode, so that a zero-filled body is never a valid command.

    - ``TORQUE``: apply ``tau`` (already limited by the controller).
    - ``DAMP``: ignore ``tau``; apply the hardware's own joint damping only (a soft brake,
      used by HOLD and FADE when the controller cannot compute a torque).
    - ``ESTOP``: ignore ``tau``; zero torque plus joint damping, latched by the hardware
      until it is restarted or explicitly reset.
    - ``IMPEDANCE``: apply ``tau`` held with the law's linearisation (``impedance``):
      ``tau − K_q (q − q_ref) − D_q (q̇ − q̇_ref)`` against the hardware's own state
      (teleop_core.control.joint_impedance).
    """

    TORQUE = 1
    DAMP = 2
    ESTOP = 3
    IMPEDANCE = 4


class JointStateFlags(enum.IntFlag):
    """Bits of ``JointState.flags``; bits not listed here must be zero."""

    NONE = 0
    #: The wrist force/torque sensor is present and ``wrench`` holds a valid reading.
    WRENCH_VALID = 1
    #: At least one joint is at (or beyond) its position limit.
    AT_JOINT_LIMIT = 2
    #: The hardware reports a fault (driver error, lost encoder); do not trust ``q``.
    FAULT = 4
    #: The operator holds the master device's clutch button (master site only).
    CLUTCH = 8
    #: The hardware's emergency stop is latched: it applies its own safe command and
    #: ignores every torque command until the stop is cleared (services/procs/estop.py).
    ESTOP = 16


class PeerCommand(enum.IntFlag):
    """Command bits of ``PeerPose.command``: requests from one side to the other."""

    NONE = 0
    #: The operator asks to (re-)engage the coupling.
    ENGAGE_REQUEST = 1
    #: The operator holds the clutch: coupling suspended, workspace to be re-indexed.
    CLUTCH = 2
    #: The sender requests an emergency stop of both sides.
    ESTOP_REQUEST = 4


def all_bits(flag_type: type[enum.IntFlag]) -> int:
    """The OR of every defined bit of ``flag_type``."""
    bits = 0
    for member in flag_type:
        bits |= int(member)
    return bits
