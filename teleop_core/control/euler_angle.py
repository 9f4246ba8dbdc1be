"""The Euler-angle (Z-Y-Z) orientation coupling, kept only to reproduce the paper's Fig. 1.

Eq. (17) with orientation as Z-Y-Z angles φ = [α, β, γ] of each tool relative to a reference
frame ``R_ref`` (the paper's Fig. 1 starts "at the identity": pass the start orientation):

    e_o = wrap(φ_s − φ_m),     ė_o = E⁻¹(φ_s) ω_s − E⁻¹(φ_m) ω_m,

so the orientation rows of each side's Jacobian are ``E⁻¹(φ) J_ω``. ``E⁻¹`` carries
cosec β (:func:`teleop_core.euler_angles.zyz_inverse_rate_matrix`): near β = 0 the torques
this law demands grow without bound, and at the identity α and γ jump by 90° for any small
rotation about x. The Euler-parameter coupling (:func:`~teleop_core.control.pose.coupling_error`)
has neither problem. Select with ``orientation="euler_zyz"`` in the scenario runner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from teleop_core import euler_angles, euler_params
from teleop_core.control.pose import CouplingError, PoseTwist

__all__ = ["ZyzCoupling"]


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class ZyzCoupling:
    """Callable ``(master, slave) -> CouplingError`` with Z-Y-Z angles relative to ``R_ref``."""

    R_ref: np.ndarray = field(default_factory=lambda: np.eye(3))

    def angles(self, pose: PoseTwist) -> np.ndarray:
        R = self.R_ref.T @ euler_params.to_matrix(pose.eps)
        return euler_angles.zyz_from_matrix(R)

    def __call__(self, master: PoseTwist, slave: PoseTwist) -> CouplingError:
        phi_m, phi_s = self.angles(master), self.angles(slave)
        G_m = euler_angles.zyz_inverse_rate_matrix(phi_m) @ self.R_ref.T
        G_s = euler_angles.zyz_inverse_rate_matrix(phi_s) @ self.R_ref.T
        with np.errstate(over="ignore", invalid="ignore"):
            e_dot_o = G_s @ slave.angular_rad_per_s - G_m @ master.angular_rad_per_s
        e = np.concatenate([slave.position_m - master.position_m, _wrap(phi_s - phi_m)])
        e_dot = np.concatenate([slave.linear_m_per_s - master.linear_m_per_s, e_dot_o])
        return CouplingError(e, e_dot, np.full((3, 3), np.nan), math.nan, G_m, G_s)
