"""The remote site's hardware: the 7-DOF KUKA iiwa in its environment, with a wrist sensor.

* pybullet_data's ``kuka_iiwa/model.urdf`` (with a collision-only tool tip on link 7, see
  :mod:`sim_hw.iiwa_urdf`), fixed base at the origin, gravity on (``physics.gravity_m_per_s2``).
* Torque control on all 7 joints, limits from ``teleop_core``'s ``slave_arm()``; the URDF's
  joint damping (0.5) is replaced by ``joint_damping_nm_s_per_rad`` (default 0).
* The tool frame is ``lbr_iiwa_link_7``'s frame (pybullet link 6), as in ``slave_arm()``.
* Environment: table and wall (:mod:`sim_hw.environment`); wrist F/T sensor
  (:mod:`sim_hw.ft_sensor`): ``ArmState.wrench`` is the wrench of the environment on the
  tool, base frame, moments about the tool point, noisy and optionally filtered.
* The controller's gravity torque must come from :class:`sim_hw.gravity.GravityModel`
  (its own copy of the model), never from this world's client.
"""

from __future__ import annotations

import numpy as np
import pybullet
from pydantic import BaseModel, ConfigDict, Field

from sim_hw.environment import EnvironmentConfig, build_environment
from sim_hw.ft_sensor import FTSensor, FTSensorConfig, contact_wrench, sensed_contacts
from sim_hw.iiwa_urdf import IIWA_TOOL_LINK_INDEX, iiwa_urdf_path
from sim_hw.physics import PhysicsConfig, make_client
from sim_hw.pybullet_arm import PybulletArm
from teleop_core.kinematics import slave_arm

__all__ = ["SLAVE_HOME_Q", "IiwaSlaveSim", "SlaveSiteConfig"]

#: Home configuration: tool at about (0.604, 0, 0.459) m, tool z axis pointing down.
SLAVE_HOME_Q = np.array([0.0, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0])
SLAVE_HOME_Q.flags.writeable = False


class SlaveSiteConfig(BaseModel):
    """Everything the slave hardware simulation is configured by.

    ``tool_tip_length_m``: distance from link 7's frame origin to the centre of the tool
    tip's end sphere along link 7's z axis (0: no tip, contact through link 7's own mesh).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    physics: PhysicsConfig = Field(default_factory=PhysicsConfig)
    environment: EnvironmentConfig = Field(default_factory=EnvironmentConfig)
    ft_sensor: FTSensorConfig = Field(default_factory=FTSensorConfig)
    tool_tip_length_m: float = Field(0.12, ge=0.0)
    tool_tip_radius_m: float = Field(0.02, gt=0.0)
    joint_damping_nm_s_per_rad: float = Field(0.0, ge=0.0)

    def urdf_path(self) -> str:
        """The slave URDF this configuration loads (shared with the gravity model)."""
        return iiwa_urdf_path(self.tool_tip_length_m, self.tool_tip_radius_m)


class IiwaSlaveSim(PybulletArm):
    """The simulated iiwa, an :class:`~sim_hw.interface.ArmHardware` (dof 7)."""

    def __init__(self, config: SlaveSiteConfig | None = None) -> None:
        config = config or SlaveSiteConfig()
        self.config = config
        client = make_client(config.physics)
        body = client.loadURDF(config.urdf_path(), [0.0, 0.0, 0.0], useFixedBase=True,
                               flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        super().__init__(client, body, slave_arm(), IIWA_TOOL_LINK_INDEX, config.physics,
                         SLAVE_HOME_Q, config.joint_damping_nm_s_per_rad)
        for link in range(-1, client.getNumJoints(body)):
            client.changeDynamics(body, link, lateralFriction=1.0)
        self.environment = build_environment(client, config.environment)
        self._sensed = frozenset({IIWA_TOOL_LINK_INDEX})
        self._sensor = FTSensor(config.ft_sensor, config.physics.control_period_s)
        self._get_contact_points = client.getContactPoints  # bound once, as the base's calls
        self.reset()

    @property
    def raw_wrench(self) -> np.ndarray:
        """Noise-free contact wrench of the last control period (same conventions)."""
        return self._raw.copy()

    def _on_reset(self) -> None:
        self._sensor.reset()
        self._acc = np.zeros(6)
        self._raw = np.zeros(6)
        self._wrench = np.zeros(6)

    def _substep_done(self) -> None:
        sensed = sensed_contacts(self._get_contact_points(), self._body, self._sensed)
        if sensed:  # the tool point only where there is a moment to take about it
            point = self._get_link_state(self._body, IIWA_TOOL_LINK_INDEX)[4]
            self._acc += contact_wrench(sensed, point)

    def _step_done(self) -> None:
        self._raw = self._acc / self._physics.substeps
        self._acc = np.zeros(6)
        self._wrench = self._sensor.measure(self._raw)

    def _measured_wrench(self) -> np.ndarray:
        return self._wrench
