"""A tool pose with its twist, and the coupling error of eqs. (15), (43)-(45).

``PoseTwist`` is what each side publishes for its peer (position, Euler parameters,
linear and angular velocity, all in the common frame of the workspace mapping).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from teleop_core.euler_params import relative_unchecked
from teleop_core.poses import PoseTwist

__all__ = ["CouplingError", "Orientation", "PoseTwist", "coupling_error", "relative_and_w"]


@dataclass(frozen=True)
class CouplingError:
    """``e = [Δx; δε̂]`` and ``ė = [Δẋ; W(ω_s − ω_m)]`` (eq. 45), with W (eq. 44) and δε4.

    ``G_m``/``G_s`` map each side's angular velocity into the rate of the orientation error
    (``ė_o = G_s ω_s − G_m ω_m``); both are W for Euler parameters (eq. 43). The Euler-angle
    variant kept for comparison (:mod:`teleop_core.control.euler_angle`) has two different
    inverse rate matrices there, and no W (``nan``).
    """

    e: np.ndarray
    e_dot: np.ndarray
    W: np.ndarray
    delta_eps4: float
    G_m: np.ndarray
    G_s: np.ndarray


#: The coupling error's signature (``coupling_error``, or the Euler-angle variant of
#: :mod:`teleop_core.control.euler_angle`): ``(master, slave) → CouplingError``.
Orientation = Callable[[PoseTwist, PoseTwist], CouplingError]


def coupling_error(master: PoseTwist, slave: PoseTwist) -> CouplingError:
    """Error from the master to the slave: ``Δx = x_s − x_m`` and δε̂ of eq. (15), in {M}.

    ``q ≡ −q``: if the two quaternions lie in opposite hemispheres (δε4 < 0) the slave's is
    negated first, so that δε̂ always points along the *short* rotation and δε4 ≥ 0. W is
    linear in ε_S, so it is computed from the same (possibly negated) ε_S and
    ``d(δε̂)/dt = W (ω_s − ω_m)`` stays exact.
    """
    eps_m, eps_s = master.eps, slave.eps
    d, W = relative_and_w(eps_m, eps_s)
    if d[3] < 0.0:  # δε4 = ε_M·ε_S: opposite hemispheres
        d, W = relative_and_w(eps_m, -eps_s)
    e = np.concatenate((slave.position_m - master.position_m, d[:3]))
    e_dot = np.concatenate((slave.linear_m_per_s - master.linear_m_per_s,
                            W @ (slave.angular_rad_per_s - master.angular_rad_per_s)))
    return CouplingError(e, e_dot, W, float(d[3]), W, W)


def relative_and_w(eps_m: np.ndarray, eps_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``[δε̂, δε4]`` (eqs. 15-16) and W (eq. 44) together, in scalar arithmetic.

    δε is :func:`teleop_core.euler_params.relative_unchecked` (the validated
    :func:`~teleop_core.euler_params.relative` without its input check); W has the values of
    :func:`~teleop_core.euler_params.w_matrix` (checked in tests), without its validation:
    this is the per-tick path, fed with already validated unit quaternions.
    ``W = ½ (ε̂_S ε̂_Mᵀ + (ε_S4 I − [ε̂_S]×)(ε_M4 I − [ε̂_M]×))``, written out entry by entry.
    """
    d = relative_unchecked(eps_m, eps_s)
    x1, y1, z1, w1 = eps_m.tolist()
    x2, y2, z2, w2 = eps_s.tolist()
    W = np.array(
        [
            [0.5 * (x2 * x1 + w2 * w1 - z2 * z1 - y2 * y1),
             0.5 * (x2 * y1 + w2 * z1 + z2 * w1 + y2 * x1),
             0.5 * (x2 * z1 - w2 * y1 + z2 * x1 - y2 * w1)],
            [0.5 * (y2 * x1 - z2 * w1 - w2 * z1 + x2 * y1),
             0.5 * (y2 * y1 - z2 * z1 + w2 * w1 - x2 * x1),
             0.5 * (y2 * z1 + z2 * y1 + w2 * x1 + x2 * w1)],
            [0.5 * (z2 * x1 + y2 * w1 + x2 * z1 + w2 * y1),
             0.5 * (z2 * y1 + y2 * z1 - x2 * w1 - w2 * x1),
             0.5 * (z2 * z1 - y2 * y1 - x2 * x1 + w2 * w1)],
        ]
    )
    return d, W
