"""The slave's environment: a table and a rigid wall, static boxes with a soft contact model.

Geometry (base frame of the iiwa, z up, the arm at the origin facing +x):

* table: a slab whose top is the plane ``z = table_top_z_m`` over ``table_x_range_m`` ×
  ``table_y_range_m``;
* wall: a box whose face towards the robot is the plane ``x = wall_x_m``,
  ``wall_thickness_m`` deep, spanning ``wall_y_range_m``, from the table top (or z = 0 without
  a table) up to ``wall_top_z_m``. The default wall is low (a step on the table): its top is
  below the wrist of the arm in the home pose, so that pushing towards it with the tool
  pointing down touches it with the tool tip only (what the wrist sensor sees).

Contact is pybullet's soft contact: ``contact_stiffness_n_per_m`` and
``contact_damping_n_s_per_m`` are set on the environment bodies (``changeDynamics``
contactStiffness/contactDamping; Bullet turns them into ERP/CFM, implicitly, so any value is
stable). They apply **per contact point**; the capsule tool tip against a flat face makes one
point. ``lateral_friction`` is the Coulomb coefficient of the contact (the arm's links are set
to 1.0, and Bullet multiplies the two).
"""

from __future__ import annotations

import pybullet
from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["EnvironmentConfig", "build_environment"]

_Range = tuple[float, float]


class EnvironmentConfig(BaseModel):
    """Table, wall and contact parameters of the slave site (m, N/m, N·s/m)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    table_enabled: bool = True
    table_top_z_m: float = 0.20
    table_x_range_m: _Range = (0.35, 1.05)
    table_y_range_m: _Range = (-0.6, 0.6)
    table_thickness_m: float = Field(0.05, gt=0.0)
    wall_enabled: bool = True
    wall_x_m: float = 0.73
    wall_thickness_m: float = Field(0.10, gt=0.0)
    wall_y_range_m: _Range = (-0.4, 0.4)
    wall_top_z_m: float = 0.39
    contact_stiffness_n_per_m: float = Field(3.0e4, gt=0.0)
    contact_damping_n_s_per_m: float = Field(300.0, ge=0.0)
    lateral_friction: float = Field(0.3, ge=0.0)

    @model_validator(mode="after")
    def _ordered(self) -> EnvironmentConfig:
        for name in ("table_x_range_m", "table_y_range_m", "wall_y_range_m"):
            lo, hi = getattr(self, name)
            if not lo < hi:
                raise ValueError(f"{name}: lower bound {lo} must be below upper bound {hi}")
        if self.wall_enabled and not self.wall_top_z_m > self.wall_bottom_z_m:
            raise ValueError(
                f"wall_top_z_m ({self.wall_top_z_m}) must be above the wall's foot "
                f"({self.wall_bottom_z_m}: the table top, or 0 without a table)"
            )
        return self

    @property
    def wall_bottom_z_m(self) -> float:
        return self.table_top_z_m if self.table_enabled else 0.0


def _box(client, lo: tuple[float, float, float], hi: tuple[float, float, float]) -> int:
    half = [0.5 * (h - low) for low, h in zip(lo, hi, strict=True)]
    centre = [0.5 * (h + low) for low, h in zip(lo, hi, strict=True)]
    shape = client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
    visual = client.createVisualShape(pybullet.GEOM_BOX, halfExtents=half,
                                      rgbaColor=[0.6, 0.5, 0.4, 1.0])
    return client.createMultiBody(0.0, shape, visual, basePosition=centre)


def build_environment(client, config: EnvironmentConfig) -> dict[str, int]:
    """Create the static bodies of ``config`` in ``client``; returns ``{"table": id, ...}``."""
    bodies: dict[str, int] = {}
    if config.table_enabled:
        z = config.table_top_z_m
        (x0, x1), (y0, y1) = config.table_x_range_m, config.table_y_range_m
        bodies["table"] = _box(client, (x0, y0, z - config.table_thickness_m), (x1, y1, z))
    if config.wall_enabled:
        x = config.wall_x_m
        y0, y1 = config.wall_y_range_m
        bodies["wall"] = _box(client, (x, y0, config.wall_bottom_z_m),
                              (x + config.wall_thickness_m, y1, config.wall_top_z_m))
    for body in bodies.values():
        client.changeDynamics(body, -1, contactStiffness=config.contact_stiffness_n_per_m,
                              contactDamping=config.contact_damping_n_s_per_m,
                              lateralFriction=config.lateral_friction)
    return bodies
