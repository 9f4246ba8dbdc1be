"""Fixed workspace mapping between the master's and the slave's workspaces.

The arms differ in size and mounting, so the master's tool pose is mapped into the *common
frame* (the slave's base frame) before the coupling error is formed:

    p' = s R_map p + p_offset,     R' = R_map R R_align,
    v' = s R_map v,                ω' = R_map ω,          J' = diag(s R_map, R_map) J.

``s`` is the position scale, ``R_map`` the rotation from the master base to the slave base,
``R_align`` the constant rotation from the master's tool frame to the slave's (their tool
frames differ). Because the master's Jacobian is mapped with the same transform, the master
feels ``s`` times the coupling force; with ``K_pm = α K_ps`` the operator feels
``α s F_contact`` at steady state (eq. 31). Clutch and re-indexing build on :meth:`indexed`;
:func:`pose_distance` measures how far a mapped pose moved (whether an outage needs one).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, PositiveFloat

from teleop_core import euler_params as ep
from teleop_core._types import ArrayLike, FloatArray
from teleop_core.euler_angles import rpy_to_matrix
from teleop_core.poses import PoseTwist

__all__ = ["MappingConfig", "WorkspaceMapping", "pose_distance"]


def pose_distance(p_a: ArrayLike, eps_a: ArrayLike, p_b: ArrayLike,
                  eps_b: ArrayLike) -> tuple[float, float]:
    """``(|p_b − p_a|, |δε̂|)``: how far pose b is from pose a (positions in metres, Euler
    parameters scalar-last ``[ε̂, ε4]``), as a distance and the norm of the vector part of
    their relative Euler parameters (eq. 15, with the errata's sign
    convention; ≈ half the rotation angle in radians when small). Frame-independent as long
    as both poses are in the same frame (both norms are invariant under a rotation of it)."""
    d = np.asarray(p_b, dtype=float) - np.asarray(p_a, dtype=float)
    a, b = np.asarray(eps_a, dtype=float), np.asarray(eps_b, dtype=float)
    de = ep.relative_unchecked(a, b)[:3]  # eq. (15): δε̂ of b seen from a
    return float(np.sqrt(d @ d)), float(np.sqrt(de @ de))


@dataclass(frozen=True)
class WorkspaceMapping:
    """``scale`` (dimensionless), ``R_slave_master`` and ``R_align`` (3×3), ``p_offset_m``."""

    scale: float = 1.0
    R_slave_master: np.ndarray = field(default_factory=lambda: np.eye(3))
    p_offset_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    R_align: np.ndarray = field(default_factory=lambda: np.eye(3))
    #: Set per instance by ``__post_init__`` (the identity base rotation); a ClassVar only for
    #: the type checker, so that it is not a dataclass field.
    _unrotated: ClassVar[bool] = False

    def __post_init__(self) -> None:
        if not (np.isfinite(self.scale) and self.scale > 0.0):
            raise ValueError(f"scale: must be a positive finite number, got {self.scale}")
        # The per-tick path skips the base rotation when it is the identity (the default).
        object.__setattr__(self, "_unrotated", bool(np.array_equal(self.R_slave_master,
                                                                   np.eye(3))))

    def map_pose(self, T_base_tool: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position and Euler parameters of a master tool pose in the common frame."""
        if self._unrotated:
            p = self.scale * T_base_tool[:3, 3] + self.p_offset_m
            return p, ep.from_matrix_unchecked(T_base_tool[:3, :3] @ self.R_align)
        R = self.R_slave_master
        p = self.scale * (R @ T_base_tool[:3, 3]) + self.p_offset_m
        return p, ep.from_matrix_unchecked(R @ T_base_tool[:3, :3] @ self.R_align)

    def map_jacobian(self, J_base: np.ndarray) -> np.ndarray:
        """``diag(s R_map, R_map) J``: the master's Jacobian in the common frame."""
        if self._unrotated:
            out = J_base.copy()
            out[:3] *= self.scale
            return out
        R = self.R_slave_master
        out = np.empty_like(J_base)
        out[:3] = self.scale * (R @ J_base[:3])
        out[3:] = R @ J_base[3:]
        return out

    def map_state(self, T_base_tool: FloatArray, J_base: FloatArray,
                  qd: ArrayLike) -> tuple[PoseTwist, np.ndarray]:
        """The mapped pose and twist (from ``J q̇``) and the mapped Jacobian."""
        J = self.map_jacobian(J_base)
        twist = J @ qd
        p, eps = self.map_pose(T_base_tool)
        return PoseTwist(p, eps, twist[:3], twist[3:]), J

    def unmap_offset(self, offset_common_m: ArrayLike,
                     rotvec_common_rad: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """A displacement and rotation vector of the common frame seen in the master's base:
        ``(R_mapᵀ d / s, R_mapᵀ r)`` (scripted operators are written in the common frame)."""
        R = self.R_slave_master
        return R.T @ np.asarray(offset_common_m) / self.scale, R.T @ np.asarray(rotvec_common_rad)

    def indexed(self, T_master_tool: np.ndarray, T_slave_tool: np.ndarray) -> WorkspaceMapping:
        """The same scale and base rotation, with offset and alignment chosen so that the
        master pose ``T_master_tool`` maps exactly onto ``T_slave_tool`` (indexing)."""
        R = self.R_slave_master
        R_align = (R @ T_master_tool[:3, :3]).T @ T_slave_tool[:3, :3]
        p_offset = T_slave_tool[:3, 3] - self.scale * (R @ T_master_tool[:3, 3])
        return replace(self, p_offset_m=p_offset, R_align=R_align)


class MappingConfig(BaseModel):
    """Configured part of the mapping: position scale and base rotation (the offset and the
    tool alignment are indexed at engagement, :meth:`WorkspaceMapping.indexed`)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    scale: PositiveFloat = 1.5
    rotation_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def mapping(self) -> WorkspaceMapping:
        R = rpy_to_matrix(np.radians(self.rotation_rpy_deg))
        return WorkspaceMapping(scale=self.scale, R_slave_master=R)

