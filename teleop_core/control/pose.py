"""A tool pose with its twist, and the coupling error of eqs. (15), (43)-(45).

``PoseTwist`` is what each side publishes for its peer (position, Euler parameters,
linear and angular velocity, all in the common frame of the workspace mapping).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from teleop_core._validate import as_array, as_unit_quaternion
from teleop_core.euler_params import _relative, _w_matrix

__all__ = ["CouplingError", "PoseTwist", "coupling_error"]


@dataclass(frozen=True)
class PoseTwist:
    """Tool position (m), Euler parameters (scalar-last), linear (m/s) and angular (rad/s,
    base frame) velocity."""

    position_m: np.ndarray
    eps: np.ndarray
    linear_m_per_s: np.ndarray
    angular_rad_per_s: np.ndarray

    @staticmethod
    def checked(position_m, eps, linear_m_per_s, angular_rad_per_s) -> PoseTwist:
        """Build from untrusted input: shapes, finiteness and a unit quaternion enforced."""
        return PoseTwist(
            as_array("position_m", position_m, (3,)),
            as_unit_quaternion("eps", eps),
            as_array("linear_m_per_s", linear_m_per_s, (3,)),
            as_array("angular_rad_per_s", angular_rad_per_s, (3,)),
        )


@dataclass(frozen=True)
class CouplingError:
    """``e = [Δx; δε̂]`` and ``ė = [Δẋ; W(ω_s − ω_m)]`` (eq. 45), with W (eq. 44) and δε4."""

    e: np.ndarray
    e_dot: np.ndarray
    W: np.ndarray
    delta_eps4: float


def coupling_error(master: PoseTwist, slave: PoseTwist) -> CouplingError:
    """Error from the master to the slave: ``Δx = x_s − x_m`` and δε̂ of eq. (15), in {M}.

    ``q ≡ −q``: if the two quaternions lie in opposite hemispheres (δε4 < 0) the slave's is
    negated first, so that δε̂ always points along the *short* rotation and δε4 ≥ 0. W is
    linear in ε_S, so it is computed from the same (possibly negated) ε_S and
    ``d(δε̂)/dt = W (ω_s − ω_m)`` stays exact.
    """
    eps_m, eps_s = master.eps, slave.eps
    if float(eps_m @ eps_s) < 0.0:
        eps_s = -eps_s
    d = _relative(eps_m, eps_s)
    W = _w_matrix(eps_m, eps_s)
    e = np.empty(6)
    e[:3] = slave.position_m - master.position_m
    e[3:] = d[:3]
    e_dot = np.empty(6)
    e_dot[:3] = slave.linear_m_per_s - master.linear_m_per_s
    e_dot[3:] = W @ (slave.angular_rad_per_s - master.angular_rad_per_s)
    return CouplingError(e, e_dot, W, float(d[3]))
