"""Craig's modified Denavit-Hartenberg parameters (the convention of the paper's Fig. 2 table).

For link ``i`` the row is ``(α_{i−1}, a_{i−1}, d_i, θ_i)`` and
``T_{i−1,i} = RotX(α_{i−1}) TransX(a_{i−1}) RotZ(θ_i) TransZ(d_i)``. Since ``TransZ(d_i)``
commutes with ``RotZ(θ_i)``, this is the fixed transform ``RotX(α) TransX(a) TransZ(d)``
followed by the joint rotation about z, which is what :class:`~.chain.Joint` stores.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from teleop_core.kinematics.chain import Joint

__all__ = ["DHRow", "dh_fixed_transform", "dh_joint"]


@dataclass(frozen=True)
class DHRow:
    """One row of a modified DH table: angles in degrees as printed, lengths in metres."""

    alpha_prev_deg: float
    a_prev_m: float
    d_m: float
    offset_deg: float


def dh_fixed_transform(row: DHRow) -> np.ndarray:
    """``RotX(α_{i−1}) TransX(a_{i−1}) TransZ(d_i)`` as a 4×4 matrix."""
    al = math.radians(row.alpha_prev_deg)
    ca, sa = math.cos(al), math.sin(al)
    T = np.eye(4)
    T[:3, :3] = [[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]]
    T[:3, 3] = [row.a_prev_m, -sa * row.d_m, ca * row.d_m]
    return T


def dh_joint(name: str, row: DHRow, **limits: Any) -> Joint:
    """A :class:`Joint` from a DH row; ``limits`` are passed to :class:`Joint`."""
    return Joint(name, dh_fixed_transform(row), math.radians(row.offset_deg), **limits)
