"""Euler angles, kept to show why the controller does *not* use them (paper, Fig. 1).

Two sets, both ``[alpha, beta, gamma]`` in radians:

* **Z-Y-Z** (rotating axes): ``R = Rz(alpha) Ry(beta) Rz(gamma)``, beta in [0, π].
* **Roll-pitch-yaw** (fixed axes x, then y, then z): ``R = Rz(gamma) Ry(beta) Rx(alpha)``,
  beta in [−π/2, π/2].

The rate matrices map angle rates to the angular velocity in the base frame,
``omega_base = E(angles) @ angle_rates``. Their inverses are what an Euler-angle stiffness or
resolved-rate controller needs (eq. 17 with orientation as Euler angles), and they contain
``cosec(beta)`` (Z-Y-Z; det E = −sin beta) or ``sec(beta)`` (RPY; det E = cos beta) [Fu,87].

The paper's argument (Fig. 1): to rotate by a small theta about x starting from the identity,
the Z-Y-Z set must go from (0, 0, 0) to (−90°, theta, +90°): alpha and gamma jump by 90° however
small theta is, so their rates are unbounded. Equivalently, at beta = 0 (Z-Y-Z) or
beta = ±90° (RPY) the inverse rate matrix does not exist and near it grows like 1/sin(beta)
(resp. 1/cos(beta)). Choosing another set only moves the singularity. Euler parameters have
no such singularity: their rates (eqs. 12-13, :func:`teleop_core.euler_params.rates`) are
bounded by ``|omega| / 2`` everywhere.

The inverse rate matrices do not raise at the singularity: they return honest, huge values
(the division uses ``max(|sin beta|, tiny)``, so entries are finite but ~1e308 at beta = 0 and
never NaN); :func:`zyz_condition` and :func:`rpy_condition` give the 2-norm condition number,
``inf`` exactly at the singularity.

At (or numerically at) the singularity ``from_matrix`` returns ``gamma = 0`` and puts the
whole rotation about z into alpha; near it alpha and gamma are individually ill-conditioned,
but the returned triple always reproduces the matrix to round-off.
"""

from __future__ import annotations

import math

import numpy as np

from teleop_core._types import ArrayLike
from teleop_core._validate import as_array
from teleop_core.euler_params import _as_rotation

__all__ = [
    "rpy_condition",
    "rpy_from_matrix",
    "rpy_inverse_rate_matrix",
    "rpy_rate_matrix",
    "rpy_to_matrix",
    "zyz_condition",
    "zyz_from_matrix",
    "zyz_inverse_rate_matrix",
    "zyz_rate_matrix",
    "zyz_to_matrix",
]

#: Below this |sin beta| (Z-Y-Z) or |cos beta| (RPY) from_matrix treats the set as singular.
SINGULAR_TOLERANCE = 1e-12
_TINY = np.finfo(np.float64).tiny


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _wrap(a: float) -> float:
    return math.remainder(a, 2.0 * math.pi)


def _angles(angles: ArrayLike) -> tuple[float, float, float]:
    a = as_array("angles", angles, (3,))
    return float(a[0]), float(a[1]), float(a[2])


def _safe_inverse(x: float) -> float:
    """1/x, but 1/±tiny instead of inf so that 0 · (1/x) stays 0 rather than NaN."""
    return 1.0 / math.copysign(max(abs(x), _TINY), x)


# ---------------------------------------------------------------- Z-Y-Z (rotating axes)


def zyz_to_matrix(angles: ArrayLike) -> np.ndarray:
    """``R = Rz(alpha) Ry(beta) Rz(gamma)`` for ``angles = [alpha, beta, gamma]``."""
    a, b, g = _angles(angles)
    return _rz(a) @ _ry(b) @ _rz(g)


def zyz_from_matrix(R: ArrayLike) -> np.ndarray:
    """Z-Y-Z angles of ``R``: alpha, gamma in [−π, π], beta in [0, π].

    alpha comes from the third column (``r13 = cos a sin b``, ``r23 = sin a sin b``); gamma from
    ``alpha + gamma = atan2(r21 − r12, r11 + r22)`` (weight 1 + cos b) when beta ≤ 90°, or
    ``alpha − gamma = atan2(−r21 − r12, r22 − r11)`` (weight 1 − cos b) otherwise, which stays
    accurate near beta = 0 where alpha alone is ill-conditioned.
    """
    m = _as_rotation("R", R)
    sb = math.hypot(m[2, 0], m[2, 1])
    beta = math.atan2(sb, m[2, 2])
    total = math.atan2(m[1, 0] - m[0, 1], m[0, 0] + m[1, 1])
    diff = math.atan2(-m[1, 0] - m[0, 1], m[1, 1] - m[0, 0])
    if sb < SINGULAR_TOLERANCE:
        alpha = total if m[2, 2] > 0.0 else diff
        return np.array([alpha, beta, 0.0])
    alpha = math.atan2(m[1, 2], m[0, 2])
    gamma = total - alpha if m[2, 2] >= 0.0 else alpha - diff
    return np.array([alpha, beta, _wrap(gamma)])


def zyz_rate_matrix(angles: ArrayLike) -> np.ndarray:
    """E with ``omega_base = E @ [alpha_dot, beta_dot, gamma_dot]`` (det E = −sin beta).

    Columns: z, ``Rz(alpha) y`` and ``Rz(alpha) Ry(beta) z``.
    """
    a, b, _ = _angles(angles)
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    return np.array([[0.0, -sa, ca * sb], [0.0, ca, sa * sb], [1.0, 0.0, cb]])


def zyz_inverse_rate_matrix(angles: ArrayLike) -> np.ndarray:
    """E⁻¹ with ``angle_rates = E⁻¹ @ omega_base``; entries carry cosec(beta) [Fu,87].

    Singular at beta = 0 and beta = π: returned entries are then huge (~1e308), never NaN.
    """
    a, b, _ = _angles(angles)
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    csc = _safe_inverse(sb)
    return np.array(
        [
            [-ca * cb * csc, -sa * cb * csc, 1.0],
            [-sa, ca, 0.0],
            [ca * csc, sa * csc, 0.0],
        ]
    )


def zyz_condition(angles: ArrayLike) -> float:
    """2-norm condition number of :func:`zyz_rate_matrix`: ``(1 + |cos b|) / |sin b|``.

    (EᵀE has eigenvalues 1 and 1 ± cos beta.) ``inf`` at beta = 0 or π, ≈ 2/beta near 0.
    """
    _, b, _ = _angles(angles)
    sb = abs(math.sin(b))
    return math.inf if sb == 0.0 else (1.0 + abs(math.cos(b))) / sb


# ---------------------------------------------------------------- roll-pitch-yaw (fixed axes)


def rpy_to_matrix(angles: ArrayLike) -> np.ndarray:
    """``R = Rz(gamma) Ry(beta) Rx(alpha)``, ``angles = [alpha, beta, gamma]`` (fixed x, y, z)."""
    a, b, g = _angles(angles)
    return _rz(g) @ _ry(b) @ _rx(a)


def rpy_from_matrix(R: ArrayLike) -> np.ndarray:
    """Roll-pitch-yaw of ``R``: alpha, gamma in [−π, π], beta in [−π/2, π/2].

    alpha from the third row (``r32 = cos b sin a``, ``r33 = cos b cos a``); gamma from
    ``alpha − gamma = atan2(r12 − r23, r13 + r22)`` (weight 1 + sin b) when beta ≥ 0, or
    ``alpha + gamma = atan2(−r12 − r23, r22 − r13)`` (weight 1 − sin b) otherwise.
    """
    m = _as_rotation("R", R)
    cb = math.hypot(m[2, 1], m[2, 2])
    beta = math.atan2(-m[2, 0], cb)
    diff = math.atan2(m[0, 1] - m[1, 2], m[0, 2] + m[1, 1])
    total = math.atan2(-m[0, 1] - m[1, 2], m[1, 1] - m[0, 2])
    if cb < SINGULAR_TOLERANCE:
        alpha = diff if m[2, 0] < 0.0 else total
        return np.array([alpha, beta, 0.0])
    alpha = math.atan2(m[2, 1], m[2, 2])
    gamma = alpha - diff if m[2, 0] <= 0.0 else total - alpha
    return np.array([alpha, beta, _wrap(gamma)])


def rpy_rate_matrix(angles: ArrayLike) -> np.ndarray:
    """E with ``omega_base = E @ [alpha_dot, beta_dot, gamma_dot]`` (det E = cos beta).

    Columns: ``Rz(gamma) Ry(beta) x``, ``Rz(gamma) y`` and z.
    """
    _, b, g = _angles(angles)
    cb, sb, cg, sg = math.cos(b), math.sin(b), math.cos(g), math.sin(g)
    return np.array([[cg * cb, -sg, 0.0], [sg * cb, cg, 0.0], [-sb, 0.0, 1.0]])


def rpy_inverse_rate_matrix(angles: ArrayLike) -> np.ndarray:
    """E⁻¹ with ``angle_rates = E⁻¹ @ omega_base``; entries carry sec(beta) [Fu,87].

    Singular at beta = ±π/2: returned entries are then huge (≈1.6e16 for the float nearest
    π/2, ~1e308 for an exact zero cosine), never NaN.
    """
    _, b, g = _angles(angles)
    cb, sb, cg, sg = math.cos(b), math.sin(b), math.cos(g), math.sin(g)
    sec = _safe_inverse(cb)
    return np.array(
        [
            [cg * sec, sg * sec, 0.0],
            [-sg, cg, 0.0],
            [sb * cg * sec, sb * sg * sec, 1.0],
        ]
    )


def rpy_condition(angles: ArrayLike) -> float:
    """2-norm condition number of :func:`rpy_rate_matrix`: ``(1 + |sin b|) / |cos b|``."""
    _, b, _ = _angles(angles)
    cb = abs(math.cos(b))
    return math.inf if cb == 0.0 else (1.0 + abs(math.sin(b))) / cb
