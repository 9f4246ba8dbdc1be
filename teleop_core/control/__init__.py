"""The paper's controllers: master (eqs. 17, 36a) and slave (eqs. 27, 36b, 28) stiffness laws
with Euler-parameter Jacobians (eqs. 40, 41b), gains with the stability relation, and the
Euler-angle variant kept for comparison (Fig. 1)."""

from teleop_core.control.gains import CartesianGains, CouplingGains
from teleop_core.control.laws import (
    cartesian_wrench,
    euler_param_jacobian,
    master_torque,
    redundancy_torque,
    slave_torque,
)
from teleop_core.control.master import MasterController
from teleop_core.control.pose import CouplingError, PoseTwist, coupling_error
from teleop_core.control.side import ControlTick, LimitsConfig, SideController
from teleop_core.control.slave import SlaveController

__all__ = [
    "CartesianGains",
    "ControlTick",
    "CouplingError",
    "CouplingGains",
    "LimitsConfig",
    "MasterController",
    "PoseTwist",
    "SideController",
    "SlaveController",
    "cartesian_wrench",
    "coupling_error",
    "euler_param_jacobian",
    "master_torque",
    "redundancy_torque",
    "slave_torque",
]
