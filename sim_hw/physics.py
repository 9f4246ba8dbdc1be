"""Physics configuration and the isolated, deterministic pybullet client of one site.

Every site (the master's world, the slave's world, the slave controller's gravity model) owns
its own pybullet client in ``DIRECT`` mode: no GUI, no shared state between sites, so that
one process can hold both worlds (the closed-loop reference) and a networked service can hold
one. The client is configured so that a run is bit-identical to the next one given the same
inputs: fixed time step, no real-time stepping, deterministic overlapping pairs.

The control period (one :meth:`ArmHardware.step`) is a whole number ``substeps`` of physics
steps; torques are held constant (zero-order hold) over the control period.
"""

from __future__ import annotations

import pybullet
import pybullet_data
from pybullet_utils.bullet_client import BulletClient
from pydantic import BaseModel, ConfigDict, Field, model_validator

from sim_hw.quiet import c_output_silenced

__all__ = ["OwnsClient", "PhysicsConfig", "make_client"]

#: Relative tolerance on control_period_s / physics_step_s being a whole number.
_MULTIPLE_TOLERANCE = 1e-9


class PhysicsConfig(BaseModel):
    """Time steps and solver settings of one site's physics world.

    ``gravity_m_per_s2`` is used by worlds that have gravity (the slave, the gravity model);
    the Kraft master is counterbalanced and always simulated without gravity.
    ``link_damping`` replaces Bullet's default per-link linear/angular velocity damping (0.04):
    it is 0 by default so that all dissipation in the simulation is modelled explicitly
    (joint friction, operator hand, controllers).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    physics_step_s: float = Field(0.001, gt=0.0, le=0.01)
    control_period_s: float = Field(0.001, gt=0.0, le=0.1)
    gravity_m_per_s2: tuple[float, float, float] = (0.0, 0.0, -9.81)
    solver_iterations: int = Field(50, ge=1, le=1000)
    link_damping: float = Field(0.0, ge=0.0)

    @model_validator(mode="after")
    def _whole_multiple(self) -> PhysicsConfig:
        ratio = self.control_period_s / self.physics_step_s
        n = round(ratio)
        if n < 1 or abs(ratio - n) > _MULTIPLE_TOLERANCE * max(1.0, ratio):
            raise ValueError(
                f"control_period_s ({self.control_period_s}) must be a whole multiple "
                f"(>= 1) of physics_step_s ({self.physics_step_s}); ratio is {ratio:.6g}"
            )
        return self

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control_period_s / self.physics_step_s)


def make_client(
    config: PhysicsConfig, gravity_m_per_s2: tuple[float, float, float] | None = None
) -> BulletClient:
    """A new ``DIRECT`` pybullet client configured deterministically from ``config``.

    ``gravity_m_per_s2`` overrides ``config.gravity_m_per_s2`` (the master passes zeros).
    pybullet_data is on the search path. The client disconnects when garbage-collected;
    call ``client.disconnect()`` to release it explicitly.
    """
    with c_output_silenced():  # its "argv[0]=" line
        client = BulletClient(connection_mode=pybullet.DIRECT)
    client.setAdditionalSearchPath(pybullet_data.getDataPath())
    client.resetSimulation()
    client.setPhysicsEngineParameter(
        fixedTimeStep=config.physics_step_s,
        numSubSteps=0,
        numSolverIterations=config.solver_iterations,
        deterministicOverlappingPairs=1,
        enableConeFriction=1,
    )
    client.setRealTimeSimulation(0)
    g = config.gravity_m_per_s2 if gravity_m_per_s2 is None else gravity_m_per_s2
    client.setGravity(*g)
    return client


class OwnsClient:
    """Mixin: the object owns one pybullet client (``self._client``); ``close()`` and the
    context manager disconnect it once."""

    _client = None

    def close(self) -> None:
        """Disconnect the pybullet client (the object is unusable afterwards)."""
        if self._client is not None:
            self._client.disconnect()
            self._client = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
