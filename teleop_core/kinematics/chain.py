"""A serial chain of revolute joints: the robot description (model) and its forward kinematics.

Model/data split (as in pinocchio): :class:`ChainModel` never changes after construction;
:meth:`ChainModel.compute` returns a :class:`ChainData` holding everything of one configuration
(all joint frames, the tool pose, the Jacobian) so that a control tick computes FK once.

Every joint ``i`` is described by a fixed transform ``T_parent_joint`` (from the previous joint
frame, or the base, to joint ``i``'s frame at zero angle) followed by a rotation about the
joint frame's local z axis by ``q_i + offset_i``. Both the modified DH parameters of Craig
(the Kraft, see :mod:`teleop_core.kinematics.dh`) and URDF joint origins with ``axis = z``
(the iiwa) are of this form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from teleop_core._linalg import cross_rows
from teleop_core._types import ArrayLike
from teleop_core._validate import as_array

__all__ = ["ChainData", "ChainModel", "Joint"]

#: ``a × b = _CROSS @ vec(a bᵀ)`` (row-major outer product): all cross products of a chain's
#: columns in one matrix product (exact: the other coefficients are zeros).
_CROSS = np.zeros((3, 9))
_CROSS[0, 5], _CROSS[0, 7] = 1.0, -1.0
_CROSS[1, 6], _CROSS[1, 2] = 1.0, -1.0
_CROSS[2, 1], _CROSS[2, 3] = 1.0, -1.0


@dataclass(frozen=True)
class Joint:
    """One revolute joint about its frame's z axis. Angles in radians, torques in N·m."""

    name: str
    T_parent_joint: np.ndarray
    offset_rad: float = 0.0
    lower_rad: float = -math.pi
    upper_rad: float = math.pi
    effort_limit_nm: float = 10.0
    velocity_limit_rad_per_s: float = 3.0
    actuated: bool = True


@dataclass(frozen=True)
class ChainData:
    """Kinematics of one configuration ``q``: all frames in the base frame, tool pose, Jacobian.

    ``R_base_joint[i]``/``p_base_joint[i]`` are joint ``i``'s frame (z = its axis) after the
    joint rotation; ``J_base`` is the geometric Jacobian ``[v; ω]`` at the tool point (eq. 37).
    """

    q: np.ndarray
    R_base_joint: np.ndarray
    p_base_joint: np.ndarray
    T_base_tool: np.ndarray
    J_base: np.ndarray


@dataclass(frozen=True)
class ChainModel:
    """A fixed-base serial chain; ``T_flange_tool`` places the tool on the last joint frame."""

    name: str
    joints: tuple[Joint, ...]
    T_flange_tool: np.ndarray = field(default_factory=lambda: np.eye(4))
    elbow_joint: int | None = None
    _fixed: np.ndarray = field(init=False, repr=False, compare=False)
    _offsets: np.ndarray = field(init=False, repr=False, compare=False)
    _lower_rad: np.ndarray = field(init=False, repr=False, compare=False)
    _upper_rad: np.ndarray = field(init=False, repr=False, compare=False)
    _effort_limit_nm: np.ndarray = field(init=False, repr=False, compare=False)
    _actuated: np.ndarray = field(init=False, repr=False, compare=False)
    _fixed_cols: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        fixed = np.array([j.T_parent_joint for j in self.joints])
        object.__setattr__(self, "_fixed", fixed)
        object.__setattr__(self, "_fixed_cols", np.ascontiguousarray(fixed[:, :, :2]))
        object.__setattr__(self, "_offsets", np.array([j.offset_rad for j in self.joints]))
        for name in ("lower_rad", "upper_rad", "effort_limit_nm", "actuated"):
            arr = np.array([getattr(j, name) for j in self.joints])
            arr.flags.writeable = False
            object.__setattr__(self, f"_{name}", arr)

    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def lower_rad(self) -> np.ndarray:
        return self._lower_rad

    @property
    def upper_rad(self) -> np.ndarray:
        return self._upper_rad

    @property
    def effort_limit_nm(self) -> np.ndarray:
        return self._effort_limit_nm

    @property
    def actuated(self) -> np.ndarray:
        return self._actuated

    def compute(self, q: ArrayLike) -> ChainData:
        """All frames, the tool pose and the Jacobian at ``q`` (one pass over the chain).

        The joint-local transforms ``T_parent_joint RotZ(θ_i)`` are built for all joints at
        once (RotZ mixes only the first two columns). Their prefix products
        ``T_base_joint[i] = L_0 ⋯ L_i`` are a Hillis-Steele scan: ``⌈log2 n⌉`` batched matrix
        products (3 for 6 or 7 joints) instead of ``n − 1`` sequential ones, the same products
        in a different association (equal to round-off; tests compare with pybullet).
        """
        return self.compute_unchecked(as_array("q", q, (self.dof,)))

    def compute_unchecked(self, q: np.ndarray) -> ChainData:
        """:meth:`compute` for a float64 array of shape ``(dof,)`` (the controllers' per-tick
        path: their ``q`` comes from a validated message; a non-finite ``q`` gives non-finite
        results, which the torque limit turns into a zero command)."""
        theta = q + self._offsets
        c, s = np.cos(theta), np.sin(theta)
        rot = np.empty((len(theta), 2, 2))  # the 2×2 block of RotZ(θ_i)
        rot[:, 0, 0] = rot[:, 1, 1] = c
        rot[:, 1, 0] = s
        rot[:, 0, 1] = -s
        frames = self._fixed.copy()  # F @ RotZ(θ): only the first two columns change
        frames[:, :, :2] = self._fixed_cols @ rot
        step, n = 1, self.dof
        while step < n:
            frames[step:] = frames[:-step] @ frames[step:]
            step *= 2
        T_base_tool = frames[-1] @ self.T_flange_tool
        p_all = frames[:, :3, 3]
        z = frames[:, :3, 2].T
        d = (T_base_tool[:3, 3] - p_all).T
        J = np.empty((6, n))
        J[3:] = z
        J[:3] = _CROSS @ (z[:, None, :] * d[None, :, :]).reshape(9, n)  # z_i × (p − p_i)
        return ChainData(q, frames[:, :3, :3], p_all, T_base_tool, J)

    def fk(self, q: ArrayLike) -> np.ndarray:
        """4×4 pose of the tool frame in the base frame, ``T_base_tool``."""
        return self.compute(q).T_base_tool

    def link_frames(self, q: ArrayLike) -> np.ndarray:
        """(dof, 4, 4) poses of every joint frame in the base frame (after the joint rotation)."""
        data = self.compute(q)
        T = np.zeros((self.dof, 4, 4))
        T[:, :3, :3] = data.R_base_joint
        T[:, :3, 3] = data.p_base_joint
        T[:, 3, 3] = 1.0
        return T

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        """6×dof geometric Jacobian ``[v; ω]`` in the base frame at the tool point (eq. 37)."""
        return self.compute(q).J_base

    def elbow_position(self, q: ArrayLike) -> np.ndarray:
        """Position of the elbow (origin of joint ``elbow_joint``'s frame) in the base frame."""
        return self.compute(q).p_base_joint[self._elbow_index()]

    def elbow_jacobian(self, q: ArrayLike) -> np.ndarray:
        """3×dof positional Jacobian of the elbow point: ``ẋ_elb = J_elb q̇`` (for eq. 28)."""
        return elbow_jacobian(self.compute(q), self._elbow_index())

    def _elbow_index(self) -> int:
        if self.elbow_joint is None:
            raise ValueError(f"{self.name}: the chain has no elbow joint")
        return self.elbow_joint


def elbow_jacobian(data: ChainData, k: int) -> np.ndarray:
    """Positional Jacobian at the origin of joint frame ``k`` from precomputed ``data``."""
    n = data.q.shape[0]
    J = np.zeros((3, n))
    p = data.p_base_joint[k]
    z = data.R_base_joint[: k + 1, :, 2]
    J[:, : k + 1] = cross_rows(z, p - data.p_base_joint[: k + 1]).T
    return J
