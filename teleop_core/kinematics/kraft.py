"""The Kraft KMC 9100 master of the paper: DH table of Fig. 2 and the closed-form Jacobian (A1).

The table (errata-checked, modified DH; ``θ_i = q_i + offset_i``):

====  ==========  ==========  ========  ==========
 i    α_{i−1}°    a_{i−1} m    d_i m    offset°
====  ==========  ==========  ========  ==========
 1       0          0           0          0
 2      90          0          d2        +90
 3       0          a2          0        −90
 4     −90          a3         d4          0
 5      90          0           0        +90
 6      90          0          d6          0
====  ==========  ==========  ========  ==========

with d2 = 0.073, d4 = 0.084, d6 = 0.114, a2 = 0.178, a3 = 0.203 (m). The tool frame is DH
frame 6. Wrist roll (joint 6) is not actuated. The arm is counterbalanced (τ_m,grav ≡ 0).
Joint limits and torque limits are not in the paper; the values here are this project's
choice for a light desktop master (documented in docs/conventions.md).
"""

from __future__ import annotations

import math

import numpy as np

from teleop_core._types import ArrayLike
from teleop_core._validate import as_array
from teleop_core.kinematics.chain import ChainModel
from teleop_core.kinematics.dh import DHRow, dh_joint

__all__ = ["KRAFT_DH", "kraft_jacobian_frame3", "kraft_master"]

D2, D4, D6, A2, A3 = 0.073, 0.084, 0.114, 0.178, 0.203

KRAFT_DH: tuple[DHRow, ...] = (
    DHRow(0.0, 0.0, 0.0, 0.0),
    DHRow(90.0, 0.0, D2, 90.0),
    DHRow(0.0, A2, 0.0, -90.0),
    DHRow(-90.0, A3, D4, 0.0),
    DHRow(90.0, 0.0, 0.0, 90.0),
    DHRow(90.0, 0.0, D6, 0.0),
)

# (lower deg, upper deg, torque limit N·m, actuated) per joint: a light master arm.
_KRAFT_LIMITS = (
    (-90.0, 90.0, 6.0, True),
    (-60.0, 60.0, 6.0, True),
    (-60.0, 60.0, 4.0, True),
    (-120.0, 120.0, 1.0, True),
    (-80.0, 80.0, 1.0, True),
    (-150.0, 150.0, 0.0, False),
)


def kraft_master() -> ChainModel:
    """The Kraft master as a :class:`ChainModel` (tool = DH frame 6, no elbow task)."""
    joints = tuple(
        dh_joint(
            f"kraft_joint_{i + 1}",
            row,
            lower_rad=math.radians(lo),
            upper_rad=math.radians(hi),
            effort_limit_nm=tau,
            velocity_limit_rad_per_s=4.0,
            actuated=act,
        )
        for i, (row, (lo, hi, tau, act)) in enumerate(zip(KRAFT_DH, _KRAFT_LIMITS, strict=True))
    )
    return ChainModel("kraft_master", joints)


def kraft_jacobian_frame3(q: ArrayLike) -> np.ndarray:
    """Closed-form Kraft Jacobian ``[v; ω]`` at the tool point, expressed in DH frame 3.

    Appendix A1 of the paper with the errata's corrections; ``θ_i = q_i + offset_i``
    (c_i = cos θ_i, s23 = sin(θ2 + θ3)). Rotate by ``R_base_3`` to compare with
    :meth:`ChainModel.jacobian`. This is the factored fast path the paper used on its 68020.
    """
    q = as_array("q", q, (6,))
    th = q + np.radians([row.offset_deg for row in KRAFT_DH])
    _, c2, c3, c4, c5, _ = np.cos(th)
    _, _, s3, s4, s5, _ = np.sin(th)
    c23, s23 = math.cos(th[1] + th[2]), math.sin(th[1] + th[2])
    J = np.zeros((6, 6))
    J[0] = [c23 * (D2 - s4 * s5 * D6), A2 * s3 - D4 + c5 * D6, c5 * D6 - D4,
            -s4 * s5 * D6, c4 * c5 * D6, 0.0]
    J[1] = [s23 * (s4 * s5 * D6 - D2), A3 + A2 * c3 + c4 * s5 * D6, A3 + c4 * s5 * D6,
            0.0, s5 * D6, 0.0]
    J[2] = [-A2 * c2 - A3 * c23 + D4 * s23 - D6 * c4 * s5 * c23 - D6 * c5 * s23, 0.0, 0.0,
            -c4 * s5 * D6, -s4 * c5 * D6, 0.0]
    J[3] = [s23, 0.0, 0.0, 0.0, s4, c4 * s5]
    J[4] = [c23, 0.0, 0.0, 1.0, 0.0, -c5]
    J[5] = [0.0, 1.0, 1.0, 0.0, c4, -s4 * s5]
    return J
