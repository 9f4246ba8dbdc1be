"""The slave controller's own dynamic model: gravity torque τ_s,grav(q) and M(q).

A separate, purely kinematic copy of the arm in its own ``DIRECT`` client (same URDF, same
loading flags, gravity on, nothing else in that world). It is never stepped: it only answers
``calculateInverseDynamics(q, 0, 0)`` and ``calculateMassMatrix(q)``. This is how the slave
controller gets τ_s,grav (eq. 36b) from *its* model of the arm, as on a real robot, instead of
reading it out of the simulated arm's world.
"""

from __future__ import annotations

import numpy as np
import pybullet

from sim_hw.physics import OwnsClient, PhysicsConfig, make_client
from sim_hw.slave_site import SlaveSiteConfig
from teleop_core._validate import as_array

__all__ = ["GravityModel"]


class GravityModel(OwnsClient):
    """τ_grav(q) and M(q) of a fixed-base URDF arm (default: the slave of ``SlaveSiteConfig()``).

    ``gravity_m_per_s2`` defaults to ``PhysicsConfig().gravity_m_per_s2``.
    """

    def __init__(self, urdf_path: str | None = None,
                 gravity_m_per_s2: tuple[float, float, float] | None = None) -> None:
        if urdf_path is None:
            urdf_path = SlaveSiteConfig().urdf_path()
        physics = PhysicsConfig()
        self._client = make_client(physics, gravity_m_per_s2 or physics.gravity_m_per_s2)
        self._body = self._client.loadURDF(urdf_path, [0.0, 0.0, 0.0], useFixedBase=True,
                                           flags=pybullet.URDF_USE_INERTIA_FROM_FILE)
        n = self._client.getNumJoints(self._body)
        self._dof = sum(
            self._client.getJointInfo(self._body, j)[2] != pybullet.JOINT_FIXED for j in range(n)
        )
        self._zeros = [0.0] * self._dof
        self._shape = (self._dof,)
        # Bound once: BulletClient resolves attributes on every access (the per-tick path).
        self._inverse_dynamics = self._client.calculateInverseDynamics

    @classmethod
    def for_slave(cls, config=None) -> GravityModel:
        """The model matching :class:`~sim_hw.slave_site.SlaveSiteConfig` ``config``."""
        config = config or SlaveSiteConfig()
        return cls(config.urdf_path(), config.physics.gravity_m_per_s2)

    @property
    def dof(self) -> int:
        return self._dof

    def torque(self, q) -> np.ndarray:
        """Joint torques (N·m) that hold the arm still at ``q`` against gravity."""
        if not (type(q) is np.ndarray and q.dtype == np.float64 and q.shape == self._shape
                and np.isfinite(q).all()):
            q = as_array("q", q, (self._dof,))
        tau = self._inverse_dynamics(self._body, q.tolist(), self._zeros, self._zeros)
        return np.array(tau)

    def mass_matrix(self, q) -> np.ndarray:
        """dof×dof joint-space inertia matrix M(q) (kg·m²)."""
        q = as_array("q", q, (self._dof,))
        return np.asarray(self._client.calculateMassMatrix(self._body, q.tolist()))
