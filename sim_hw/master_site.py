"""The operator site's hardware: the Kraft master (generated URDF) with friction and a hand.

* Kinematics: the URDF generated from the paper's DH table (:mod:`sim_hw.kraft_urdf`),
  fixed base at the origin of its own world; the tool is link ``kraft_tool`` (DH frame 6).
* Gravity is off in the master's world: the Kraft is counterbalanced (τ_m,grav ≡ 0).
* Torque control on joints 1-5; the wrist roll (joint 6) has no motor: commands on it are
  dropped (:meth:`ArmHardware.write`), it moves only under the operator's hand.
* Joint friction: stiction + Coulomb giving the ~10% deadband of Fig. 3
  (:mod:`sim_hw.joint_friction`).
* The operator's hand (eq. 48, :mod:`sim_hw.operator`) is evaluated **every physics step**
  from pybullet's current tool pose and twist, mapped to joint torques with pybullet's
  Jacobian at ``kraft_tool`` (``τ = Jᵀ [F; M]``) and added to the held command: the hand is a
  physical spring-damper, not a sampled input. An extra external tool wrench
  (:meth:`KraftMasterSim.set_external_wrench`, held until changed) is added the same way.
* No wrist force sensor: ``ArmState.wrench`` is zero.
"""

from __future__ import annotations

import numpy as np
import pybullet
from pydantic import BaseModel, ConfigDict, Field

from sim_hw.joint_friction import FrictionConfig, JointFriction
from sim_hw.kraft_urdf import KRAFT_TOOL_LINK, kraft_urdf_path
from sim_hw.operator import HandConfig, HandModel
from sim_hw.physics import PhysicsConfig, make_client
from sim_hw.pybullet_arm import PybulletArm
from teleop_core._validate import as_array, as_unit_quaternion
from teleop_core.kinematics import kraft_master
from teleop_kernels.hand import hand_substep

__all__ = ["MASTER_HOME_Q", "KraftMasterSim", "MasterSiteConfig"]

#: Home configuration: tool at (0.317, −0.073, 0.262) m, tool z axis along base +x.
MASTER_HOME_Q = np.zeros(6)
MASTER_HOME_Q.flags.writeable = False


class MasterSiteConfig(BaseModel):
    """Everything the master hardware simulation is configured by."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    physics: PhysicsConfig = Field(default_factory=PhysicsConfig)
    friction: FrictionConfig = Field(default_factory=FrictionConfig)
    hand: HandConfig = Field(default_factory=HandConfig)


class KraftMasterSim(PybulletArm):
    """The simulated Kraft master, an :class:`~sim_hw.interface.ArmHardware` (dof 6)."""

    def __init__(self, config: MasterSiteConfig | None = None) -> None:
        config = config or MasterSiteConfig()
        self.config = config
        client = make_client(config.physics, gravity_m_per_s2=(0.0, 0.0, 0.0))
        body = client.loadURDF(kraft_urdf_path(), [0.0, 0.0, 0.0], useFixedBase=True,
                               flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        n = client.getNumJoints(body)
        names = [client.getJointInfo(body, j)[12].decode() for j in range(n)]
        model = kraft_master()
        super().__init__(client, body, model, names.index(KRAFT_TOOL_LINK), config.physics,
                         MASTER_HOME_Q)
        self._friction = JointFriction(config.friction, model.effort_limit_nm, model.actuated)
        self._hand = HandModel(config.hand)
        f, h = self._friction, config.hand
        self._chain = (np.array(model._fixed, dtype=float), np.array(model._offsets, dtype=float),
                       np.array(model.T_flange_tool, dtype=float))
        self._friction_args = (np.array(f._static, dtype=float), np.array(f._kinetic, dtype=float),
                               float(f.config.stick_velocity_rad_per_s), float(f._viscous),
                               np.array(f._deadband, dtype=float))
        self._hand_gains = np.array([h.stiffness_n_per_m, h.damping_n_s_per_m,
                                     h.rot_stiffness_nm_per_rad, h.rot_damping_nm_s_per_rad])
        self.reset()
        self._substep_torque(np.zeros(self.dof), np.zeros(self.dof))  # compile before tick 0

    @property
    def deadband_nm(self) -> np.ndarray:
        """(6,) breakaway command per joint: drive deadband plus joint stiction (N·m). A
        constant torque command below it does not move the joint at rest."""
        return self._friction.deadband_nm + self._friction.static_nm

    @property
    def friction(self) -> JointFriction:
        return self._friction

    @property
    def hand_wrench(self) -> np.ndarray:
        """The hand's wrench ``[F; M]`` on the tool in the last physics step (base frame)."""
        return self._hand_wrench.copy()

    def set_hand_target(self, position, eps, grip: float = 1.0) -> None:
        """Where the operator's hand pulls the tool: ``x_des`` (3,), ``ε_des`` (xyzw), grip."""
        self._target_pos = np.array(as_array("position", position, (3,)))
        self._target_eps = np.array(as_unit_quaternion("eps", eps))
        g = float(as_array("grip", grip, ()))
        if not 0.0 <= g <= 1.0:
            raise ValueError(f"grip: must be in [0, 1], got {g}")
        self._grip = g

    def set_hand_target_unchecked(self, position: np.ndarray, eps: np.ndarray,
                                  grip: float) -> None:
        """:meth:`set_hand_target` without its input checks, for a caller whose values are
        valid by construction (the scripted operator, every tick)."""
        self._target_pos, self._target_eps, self._grip = position, eps, grip

    def release_hand(self) -> None:
        """The operator lets go: no hand wrench until the next :meth:`set_hand_target`."""
        self._grip = 0.0

    def set_external_wrench(self, wrench) -> None:
        """An extra wrench ``[F; M]`` (base frame, about the tool point) on the tool, held."""
        self._external = np.array(as_array("wrench", wrench, (6,)))

    # -- hooks -------------------------------------------------------------------------------
    def _on_reset(self) -> None:
        self._grip = 0.0
        self._target_pos = np.zeros(3)
        self._target_eps = np.array([0.0, 0.0, 0.0, 1.0])
        self._external = np.zeros(6)
        self._hand_wrench = np.zeros(6)

    def _substep_torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Friction (Fig. 3) and the hand (eq. 48) as one compiled call
        (:func:`teleop_kernels.hand.hand_substep`; :meth:`_substep_torque_numpy` is its
        reference); the friction's zero-velocity motors are set here."""
        friction = self._friction
        if not q.flags.writeable:  # the state read last (frozen): one compiled signature
            q, qd = q.copy(), qd.copy()
        out = hand_substep(q, qd, self._tau_cmd, *self._chain, *self._friction_args,
                           self._grip, self._target_pos, self._target_eps, self._external,
                           self._hand_gains)
        n = self.dof
        if friction.config.enabled:
            self._set_motors(self._body, self._joints, pybullet.VELOCITY_CONTROL,
                             targetVelocities=self._zeros, forces=out[n:2 * n].tolist())
        self._hand_wrench = out[2 * n:]
        return out[:n]

    def _substep_torque_numpy(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The numpy reference of :meth:`_substep_torque` (pybullet's Jacobian and tool
        pose); sets the motors and the hand wrench as it does."""
        friction = self._friction
        if friction.config.enabled:
            self._set_motors(
                self._body, self._joints, pybullet.VELOCITY_CONTROL,
                targetVelocities=self._zeros, forces=friction.motor_forces(qd).tolist())
        tau = friction.viscous_torque(qd) + friction.drive_output(self._tau_cmd) - self._tau_cmd
        if self._grip == 0.0 and not self._external.any():
            self._hand_wrench = np.zeros(6)
            return tau
        J = self.jacobian(q)
        wrench = self._external.copy()
        if self._grip > 0.0:
            pos, eps = self.tool_pose()
            self._hand_wrench = self._hand.wrench_unchecked(
                self._target_pos, self._target_eps, self._grip, pos, eps, J @ qd)
            wrench += self._hand_wrench
        else:
            self._hand_wrench = np.zeros(6)
        return tau + J.T @ wrench
