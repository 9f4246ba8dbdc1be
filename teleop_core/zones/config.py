"""Configuration of the forbidden zones: pydantic models, a discriminated union on ``kind``.

All coordinates are in the common frame (the slave's base frame), metres. Example (TOML)::

    [zones]
    enabled = true
    margin_m = 0.01
    [[zones.zones]]
    kind = "half_space"            # the table top: stay above z = 0
    point_m = [0.0, 0.0, 0.0]
    normal = [0.0, 0.0, 1.0]       # points OUT of the forbidden side
    [[zones.zones]]
    kind = "box"
    center_m = [0.5, 0.0, 0.1]
    half_extents_m = [0.05, 0.05, 0.1]
    rotation_rpy_deg = [0.0, 0.0, 30.0]

``rotation_rpy_deg = [roll, pitch, yaw]`` about the fixed x, y, z axes in that order, i.e.
``R_base_box = Rz(yaw) Ry(pitch) Rx(roll)`` (:func:`teleop_core.euler_angles.rpy_to_matrix`).
The master and the slave share the geometry and the margin but have their own gains.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from teleop_core.euler_angles import rpy_to_matrix
from teleop_core.zones.base import MIN_NORMAL_NORM
from teleop_core.zones.shapes import Box, HalfSpace, Sphere
from teleop_core.zones.zone_set import ZoneSet

__all__ = ["BoxConfig", "HalfSpaceConfig", "SphereConfig", "ZoneConfig", "ZonesConfig"]

_Finite = Annotated[float, Field(allow_inf_nan=False)]
_Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
_NonNegative = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
_Vec3 = tuple[_Finite, _Finite, _Finite]


class _ZoneModel(BaseModel):
    """Common settings of the shape models; each has ``to_zone()``."""

    model_config = ConfigDict(extra="forbid", frozen=True)


class HalfSpaceConfig(_ZoneModel):
    """Forbidden: ``(p − point_m)·normal < 0``; ``normal`` points into the allowed space."""

    kind: Literal["half_space"] = "half_space"
    point_m: _Vec3
    normal: _Vec3

    @field_validator("normal")
    @classmethod
    def _non_zero(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if math.hypot(*v) < MIN_NORMAL_NORM:
            raise ValueError("zero vector has no direction")
        return v

    def to_zone(self) -> HalfSpace:
        return HalfSpace(self.point_m, self.normal)


class BoxConfig(_ZoneModel):
    """An oriented box; ``rotation_rpy_deg`` = (roll, pitch, yaw) of its axes, degrees."""

    kind: Literal["box"] = "box"
    center_m: _Vec3
    half_extents_m: tuple[_Positive, _Positive, _Positive]
    rotation_rpy_deg: _Vec3 = (0.0, 0.0, 0.0)

    def to_zone(self) -> Box:
        R = rpy_to_matrix(np.radians(self.rotation_rpy_deg))
        return Box(self.center_m, self.half_extents_m, R)  # type: ignore[arg-type]  # rows of R: Box.__post_init__


class SphereConfig(_ZoneModel):
    """A ball of ``radius_m`` about ``center_m``."""

    kind: Literal["sphere"] = "sphere"
    center_m: _Vec3
    radius_m: _Positive

    def to_zone(self) -> Sphere:
        return Sphere(self.center_m, self.radius_m)


ZoneConfig = Annotated[HalfSpaceConfig | BoxConfig | SphereConfig, Field(discriminator="kind")]


class ZonesConfig(BaseModel):
    """All zones, the band width and each side's gains (see :mod:`teleop_core.zones.zone_set`).

    The master's gains are what the operator feels (soft); the slave's back up the projection
    of its target (stiff). Disabled, or with no zones, :meth:`zone_set` returns ``None``.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    enabled: bool = False
    zones: list[ZoneConfig] = Field(default_factory=list)
    margin_m: _NonNegative = 0.01
    master_stiffness_n_per_m: _NonNegative = 400.0
    master_damping_n_s_per_m: _NonNegative = 5.0
    slave_stiffness_n_per_m: _NonNegative = 3000.0
    slave_damping_n_s_per_m: _NonNegative = 30.0

    def zone_set(self, side: Literal["master", "slave"]) -> ZoneSet | None:
        """The :class:`ZoneSet` with ``side``'s gains, or ``None`` if disabled or empty."""
        if side == "master":
            k, b = self.master_stiffness_n_per_m, self.master_damping_n_s_per_m
        elif side == "slave":
            k, b = self.slave_stiffness_n_per_m, self.slave_damping_n_s_per_m
        else:
            raise ValueError(f"side: expected 'master' or 'slave', got {side!r}")
        if not self.enabled or not self.zones:
            return None
        return ZoneSet(tuple(z.to_zone() for z in self.zones), self.margin_m, k, b)
