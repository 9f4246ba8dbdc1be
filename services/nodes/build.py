"""Build the four nodes of a cell from its :class:`~teleop_config.cell.CellConfig`.

The reference loop and every service process call these same factories, so that they run
identical objects with identical parameters. The controllers are teleop_core's, with their
default tick compiled (:mod:`teleop_kernels.controllers`).
"""

from __future__ import annotations

import numpy as np

from services.nodes.hardware import ArmNode, MasterArmNode
from services.nodes.master_control import MasterControlNode
from services.nodes.slave_control import SlaveControlNode
from sim_hw.gravity import GravityModel
from sim_hw.master_site import KraftMasterSim
from sim_hw.motions import Motion, get_motion
from sim_hw.slave_site import SLAVE_HOME_Q, IiwaSlaveSim
from teleop_core.control.euler_angle import ZyzCoupling
from teleop_core.control.pose import coupling_error
from teleop_core.friction import kraft_default_preload
from teleop_core.kinematics import kraft_master, slave_arm
from teleop_core.safety.state_machine import SafetyMachine
from teleop_kernels.controllers import CompiledMasterController, CompiledSlaveController
from teleop_kernels.hand import warm_up as hand_warm_up
from teleop_kernels.held import warm_up as held_warm_up
from teleop_kernels.wire import warm_up as wire_warm_up

__all__ = [
    "build_master_arm",
    "build_master_control",
    "build_slave_arm",
    "build_slave_control",
    "compile_kernels",
    "motion_of",
]


def motion_of(config) -> Motion:
    return get_motion(config.run.motion)


def _orientation(config):
    """The orientation coupling both sides use: Euler parameters, or Z-Y-Z relative to the
    slave's start orientation (the paper's Fig. 1 starts "at the identity")."""
    if config.control.orientation == "euler_params":
        return coupling_error
    return ZyzCoupling(R_ref=slave_arm().fk(SLAVE_HOME_Q)[:3, :3])


def build_master_arm(config, motion: Motion | None = None) -> MasterArmNode:
    arm = KraftMasterSim(config.master_site)
    return MasterArmNode(arm, motion or motion_of(config), config.mapping.mapping())


def build_slave_arm(config) -> ArmNode:
    return ArmNode(IiwaSlaveSim(config.slave_site))


def build_master_control(config) -> MasterControlNode:
    return MasterControlNode(_master_controller(config), SafetyMachine("master", config.safety))


def build_slave_control(config) -> SlaveControlNode:
    gravity = GravityModel.for_slave(config.slave_site)
    return SlaveControlNode(_slave_controller(config), SafetyMachine("slave", config.safety),
                            gravity)


def compile_kernels(config) -> None:
    """Compile the controllers' and the master site's kernels (numba keeps them in its
    on-disk cache), e.g. once in a parent process before it starts the services, so that
    they load the compiled code instead of each compiling it at start-up."""
    _master_controller(config)
    _slave_controller(config)
    hand_warm_up(kraft_master().dof)
    held_warm_up(slave_arm().dof)
    held_warm_up(kraft_master().dof)
    wire_warm_up()  # every inbox's decode checks (teleop_kernels.wire)


def _master_controller(config) -> CompiledMasterController:
    model = kraft_master()
    ctl = config.control
    preload = None
    if ctl.preload:
        preload = kraft_default_preload(model.effort_limit_nm, fractions=ctl.preload_fractions)
    controller = CompiledMasterController(
        model,
        ctl.gains.master_gains,
        config.mapping.mapping(),
        ctl.master_limits,
        _orientation(config),
        preload=preload,
        force_feedback_gain=ctl.force_feedback_gain,
    )
    if ctl.passivity.enabled:
        controller.enable_passivity(ctl.passivity, 1.0 / config.run.rate_hz, 1.0 / ctl.gains.alpha)
    controller.zones = ctl.zones.zone_set("master")
    controller.warm_up()
    return controller


def _slave_controller(config) -> CompiledSlaveController:
    model = slave_arm()
    ctl = config.control
    elbow = ctl.elbow_target_m
    if elbow is None:
        elbow = model.elbow_position(SLAVE_HOME_Q)
    controller = CompiledSlaveController(
        model, ctl.gains, np.asarray(elbow, dtype=float), ctl.slave_limits, _orientation(config)
    )
    if ctl.passivity.enabled:
        controller.enable_passivity(ctl.passivity, 1.0 / config.run.rate_hz, 1.0)
    controller.zones = ctl.zones.zone_set("slave")
    controller.warm_up()
    return controller
