"""Safety: limits applied after every law, the states of the watchdog state machine."""

from teleop_core.safety.limits import TorqueLimit, VelocityLimit, WrenchLimit
from teleop_core.safety.states import SafetyState

__all__ = ["SafetyState", "TorqueLimit", "VelocityLimit", "WrenchLimit"]
