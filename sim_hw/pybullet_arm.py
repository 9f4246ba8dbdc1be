"""The part both simulated arms share: one fixed-base body in torque control in its own client.

At construction the default velocity motors of every joint are disabled (velocity control
with force 0), Bullet's URDF joint damping and its per-link velocity damping are replaced by
explicit values, and from then on the joints are driven only by ``TORQUE_CONTROL`` each
physics step. One :meth:`step` applies the held torque command for ``substeps`` physics steps;
subclasses add their own per-physics-step torques (friction, the operator's hand) and
measurements (the wrist sensor) through the ``_substep_*`` hooks.
"""

from __future__ import annotations

import numpy as np
import pybullet

from sim_hw.interface import ArmHardware, ArmState
from sim_hw.physics import OwnsClient, PhysicsConfig
from teleop_core._validate import as_array
from teleop_core.kinematics import ChainModel

__all__ = ["PybulletArm"]


class PybulletArm(OwnsClient, ArmHardware):
    """A pybullet body behaving as a torque-controlled arm described by ``model``."""

    def __init__(self, client, body: int, model: ChainModel, tool_link: int,
                 physics: PhysicsConfig, home_q, joint_damping_nm_s_per_rad: float = 0.0) -> None:
        self._client = client
        self._body = body
        self._model = model
        self._tool_link = tool_link
        self._physics = physics
        self._home_q = as_array("home_q", home_q, (model.dof,))
        movable = [j for j in range(client.getNumJoints(body))
                   if client.getJointInfo(body, j)[2] != pybullet.JOINT_FIXED]
        names = tuple(client.getJointInfo(body, j)[1].decode() for j in movable)
        if names != model.joint_names:
            raise ValueError(f"model joints {model.joint_names} do not match the URDF's {names}")
        self._joints = movable
        self._zeros = [0.0] * model.dof
        super().__init__()
        for link in range(-1, client.getNumJoints(body)):
            client.changeDynamics(body, link, linearDamping=physics.link_damping,
                                  angularDamping=physics.link_damping)
        for j in movable:
            client.changeDynamics(body, j, jointDamping=joint_damping_nm_s_per_rad)
        client.setJointMotorControlArray(body, movable, pybullet.VELOCITY_CONTROL,
                                         targetVelocities=self._zeros, forces=self._zeros)
        self._state: ArmState | None = None
        # Hot-path calls bound once (BulletClient resolves attributes on every access).
        self._get_joint_states = client.getJointStates
        self._get_link_state = client.getLinkState
        self._set_motors = client.setJointMotorControlArray
        self._calc_jacobian = client.calculateJacobian
        self._step_simulation = client.stepSimulation
        # Only a subclass's own hook needs the joint states of every physics step.
        self._has_substep_torque = type(self)._substep_torque is not PybulletArm._substep_torque

    # -- ArmHardware -------------------------------------------------------------------------
    @property
    def model(self) -> ChainModel:
        """The kinematic description (limits, names) of this arm, from teleop_core."""
        return self._model

    @property
    def effort_limit_nm(self) -> np.ndarray:
        return self._model.effort_limit_nm

    @property
    def actuated(self) -> np.ndarray:
        return self._model.actuated

    @property
    def control_period_s(self) -> float:
        return self._physics.control_period_s

    @property
    def physics(self) -> PhysicsConfig:
        return self._physics

    def read(self) -> ArmState:
        if self._state is None:
            q, qd = self._joint_states()
            self._state = ArmState.of_own(self._tick, q, qd, self._measured_wrench())
        return self._state

    def brake(self, q) -> None:
        """Hold the joints at ``q`` with the drives' full effort (a real arm's brakes), until
        :meth:`release_brake`; torque commands are ignored meanwhile."""
        self._brake_q = as_array("q", q, (self.dof,)).tolist()

    def release_brake(self) -> None:
        if getattr(self, "_brake_q", None) is not None:
            self._brake_q = None
            self._set_motors(self._body, self._joints, pybullet.VELOCITY_CONTROL,
                             targetVelocities=self._zeros, forces=self._zeros)

    @property
    def braked(self) -> bool:
        return getattr(self, "_brake_q", None) is not None

    def step(self) -> None:
        body, joints = self._body, self._joints
        if self.braked:
            self._set_motors(body, joints, pybullet.POSITION_CONTROL,
                             targetPositions=self._brake_q,
                             forces=self.effort_limit_nm.tolist())
            for _ in range(self._physics.substeps):
                self._step_simulation()
                self._substep_done()
            self._tick += 1
            self._step_done()
            self._state = None
            return
        state = self._state  # read since the last step: the joints are still there
        for i in range(self._physics.substeps):
            tau = self._tau_cmd
            if self._has_substep_torque:
                q, qd = ((state.q, state.qd) if i == 0 and state is not None
                         else self._joint_states())
                tau = tau + self._substep_torque(q, qd)
            self._set_motors(body, joints, pybullet.TORQUE_CONTROL, forces=tau.tolist())
            self._step_simulation()
            self._substep_done()
        self._tick += 1
        self._step_done()
        self._state = None

    def reset(self, q0=None) -> None:
        q0 = self._home_q if q0 is None else as_array("q0", q0, (self.dof,))
        lo, hi = self._model.lower_rad, self._model.upper_rad
        if np.any(q0 < lo) or np.any(q0 > hi):
            raise ValueError(f"q0: outside the joint limits [{lo}, {hi}]")
        for j, v in zip(self._joints, q0, strict=True):
            self._client.resetJointState(self._body, j, float(v), 0.0)
        self.release_brake()
        self._reset_interface()
        self._on_reset()
        self._state = None

    # -- pybullet views ----------------------------------------------------------------------
    def tool_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Tool frame ``(position (3,), quaternion xyzw (4,))`` in the base frame, from pybullet."""
        ls = self._get_link_state(self._body, self._tool_link, computeForwardKinematics=1)
        return np.array(ls[4]), np.array(ls[5])

    def tool_twist(self) -> np.ndarray:
        """Tool twist ``[v; ω]`` (base frame, at the tool point) = ``J(q) q̇`` from pybullet."""
        q, qd = self._joint_states()
        return self.jacobian(q) @ qd

    def jacobian(self, q=None) -> np.ndarray:
        """6×dof geometric Jacobian ``[v; ω]`` at the tool point from pybullet (current q)."""
        q = self._joint_states()[0] if q is None else as_array("q", q, (self.dof,))
        lin, ang = self._calc_jacobian(self._body, self._tool_link, [0.0, 0.0, 0.0], q.tolist(),
                                       self._zeros, self._zeros)
        return np.vstack([np.asarray(lin), np.asarray(ang)])

    def mass_matrix(self, q=None) -> np.ndarray:
        """dof×dof joint-space inertia matrix M(q) from pybullet (current q by default)."""
        q = self._joint_states()[0] if q is None else as_array("q", q, (self.dof,))
        return np.asarray(self._client.calculateMassMatrix(self._body, q.tolist()))


    # -- hooks -------------------------------------------------------------------------------
    def _joint_states(self) -> tuple[np.ndarray, np.ndarray]:
        states = self._get_joint_states(self._body, self._joints)
        return (np.array([s[0] for s in states]), np.array([s[1] for s in states]))

    def _substep_torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Extra joint torque for the coming physics step (beyond the command)."""
        return np.zeros(self.dof)

    def _substep_done(self) -> None:
        """Called after every physics step."""

    def _step_done(self) -> None:
        """Called after the last physics step of a control period."""

    def _measured_wrench(self) -> np.ndarray:
        return np.zeros(6)

    def _on_reset(self) -> None:
        """Reset subclass state (filters, counters) in :meth:`reset`."""
