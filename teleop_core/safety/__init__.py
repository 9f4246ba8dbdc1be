"""Safety: limits applied after every law (and, later, the watchdog state machine)."""

from teleop_core.safety.limits import TorqueLimit, VelocityLimit, WrenchLimit

__all__ = ["TorqueLimit", "VelocityLimit", "WrenchLimit"]
