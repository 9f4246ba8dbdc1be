"""The controllers' configuration: gains, limits, preload, orientation representation."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from teleop_core.control.gains import CouplingGains
from teleop_core.control.passivity import PassivityConfig
from teleop_core.control.side import LimitsConfig
from teleop_core.zones import ZonesConfig

__all__ = ["ControlConfig"]


class ControlConfig(BaseModel):
    """Both controllers. ``orientation="euler_zyz"`` selects the Euler-angle comparison law
    (Fig. 1); ``preload`` switches the master's preload function (Fig. 4) on or off;
    ``elbow_target_m`` is x_elb,des of eq. (28) in the slave base frame (``None``: the
    elbow position at the slave's start configuration)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    gains: CouplingGains = Field(default_factory=CouplingGains)
    master_limits: LimitsConfig = Field(
        default_factory=lambda: LimitsConfig(max_force_n=25.0, max_orientation_torque_nm=3.0)
    )
    slave_limits: LimitsConfig = Field(default_factory=LimitsConfig)
    preload: bool = True
    #: Preload per joint as a fraction of its torque limit. The paper used 10%, and 5% on
    #: wrist pitch and yaw "to avoid a chattering at the switching line"; the PLF here has a
    #: linear blend zone around zero instead of a switch, so the wrist gets the full 10% that
    #: its drive deadband needs (no chatter: tests/sim/test_closed_loop.py).
    preload_fractions: tuple[float, float, float, float, float, float] = (
        0.10, 0.10, 0.10, 0.10, 0.10, 0.0,
    )
    orientation: Literal["euler_params", "euler_zyz"] = "euler_params"
    elbow_target_m: tuple[float, float, float] | None = None
    #: Gain k_f of the force/torque-sensor feedback to the master (Fig. 6a, dashed line);
    #: 0 switches it off (the paper's default: stiffness coupling only).
    force_feedback_gain: float = Field(default=0.0, ge=0.0)
    #: Time-domain passivity layer on the coupling channel (off: the paper's coupling).
    passivity: PassivityConfig = Field(default_factory=PassivityConfig)
    #: Virtual walls: forbidden zones in the common frame (teleop_core.control.virtual_walls).
    zones: ZonesConfig = Field(default_factory=ZonesConfig)
