"""QoS presets per stream class, chosen so that no control loop is ever blocked by the network.

- Control streams (``hw/joint_state``, ``hw/torque_cmd``, ``pose``, ``clock``, and the
  emergency stop's ``estop``: nothing is more urgent than a stop): ``express``
  (sent at once, not held back for batching), priority ``REAL_TIME`` and congestion control
  ``DROP``. Each Zenoh priority has its own transmission queue, so telemetry bursts can never
  sit in front of a torque command. ``REAL_TIME`` rather than ``INTERACTIVE_HIGH`` because these
  messages *are* the loop: a 1 kHz sample that is late is worthless, nothing else in the system
  is more urgent, and the level above it is reserved to Zenoh's own control messages. ``DROP``
  because a stale sample is superseded 1 ms later anyway, while ``BLOCK`` lets a frozen
  subscriber stall the publisher for seconds (measured, DESIGN.md).
- Status (safety state, ESTOP requests, published repeatedly): ``INTERACTIVE_HIGH``, express,
  ``DROP``: below control, above everything else; its repetition covers a dropped sample.
- Telemetry (for the recorder): ``DATA_LOW``, batched (not express), ``DROP``: it must never
  compete with control, and losing some is acceptable.
- Anything else: Zenoh's default ``DATA`` priority, not express, ``DROP``.
"""

from __future__ import annotations

from dataclasses import dataclass

import zenoh

from services.transport import keys

__all__ = ["CONTROL", "DEFAULT", "STATUS", "TELEMETRY", "QosPreset", "qos_for_stream"]


@dataclass(frozen=True)
class QosPreset:
    """The publisher options that matter to us (arguments of ``declare_publisher``)."""

    name: str
    priority: zenoh.Priority
    express: bool
    congestion_control: zenoh.CongestionControl

    def publisher_kwargs(self) -> dict[str, object]:
        """Keyword arguments for ``zenoh.Session.declare_publisher``."""
        return {
            "priority": self.priority,
            "express": self.express,
            "congestion_control": self.congestion_control,
        }


def _dropping(name: str, priority: zenoh.Priority, express: bool) -> QosPreset:
    return QosPreset(name, priority, express, zenoh.CongestionControl.DROP)


CONTROL = _dropping("control", zenoh.Priority.REAL_TIME, express=True)
STATUS = _dropping("status", zenoh.Priority.INTERACTIVE_HIGH, express=True)
TELEMETRY = _dropping("telemetry", zenoh.Priority.DATA_LOW, express=False)
DEFAULT = _dropping("default", zenoh.Priority.DATA, express=False)

_BY_STREAM: dict[str, QosPreset] = {
    keys.JOINT_STATE: CONTROL,
    keys.TORQUE_CMD: CONTROL,
    keys.POSE: CONTROL,
    keys.CLOCK: CONTROL,
    keys.ESTOP: CONTROL,
    keys.STATUS: STATUS,
    keys.TELEMETRY: TELEMETRY,
}


def qos_for_stream(stream: str) -> QosPreset:
    """The preset for a stream name (``hw/joint_state``, ``pose``, ``telemetry``, ...).

    Sub-streams inherit their parent's class (longest known prefix): ``telemetry/loop`` is
    telemetry, ``hw/joint_state/raw`` is control.
    """
    parts = stream.split("/")
    for n in range(len(parts), 0, -1):
        preset = _BY_STREAM.get("/".join(parts[:n]))
        if preset is not None:
            return preset
    return DEFAULT
