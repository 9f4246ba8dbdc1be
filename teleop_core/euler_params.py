"""Euler parameters (unit quaternions) as used by the paper, eqs. (1)-(16) and (39)-(45).

Convention: arrays are **scalar-last** ``[ε1, ε2, ε3, ε4]`` (the order of scipy's
``Rotation.as_quat`` and of pybullet), with ``ε̂ = k sin(θ/2)`` and ``ε4 = cos(θ/2)``.
A rotation matrix ``R`` maps vectors of the rotated frame into the reference frame
(``v_A = R_A_B v_B``). ``ε`` and ``−ε`` are the same orientation; functions that return a
canonical representative return ``ε4 ≥ 0`` (the paper's uniqueness restriction). Angular
velocities are expressed in the base frame {A} unless the name says otherwise.

Inputs that are not unit quaternions within 1e-3 raise ``ValueError``; smaller deviations
are normalised silently.
"""

from __future__ import annotations

import math

import numpy as np

from teleop_core._types import ArrayLike, FloatArray
from teleop_core._validate import as_array, as_unit_quaternion

__all__ = [
    "IDENTITY",
    "angle",
    "canonical",
    "from_axis_angle",
    "from_matrix",
    "from_matrix_unchecked",
    "inverse",
    "multiply",
    "normalize",
    "rates",
    "relative",
    "relative_batch",
    "relative_unchecked",
    "skew",
    "to_matrix",
    "w_matrix",
]

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


#: Tolerance on ‖RᵀR − I‖ (max entry) and on |det R − 1| accepted by :func:`from_matrix`.
ROTATION_TOLERANCE = 1e-3


def skew(v: ArrayLike) -> np.ndarray:
    """Cross-product matrix ``[v]×`` of eq. (11): ``skew(a) @ b == a × b``."""
    return _skew(as_array("v", v, (3,)))


def _skew(v: np.ndarray) -> np.ndarray:
    x, y, z = v[0], v[1], v[2]
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def normalize(eps: ArrayLike) -> np.ndarray:
    """Scale ``eps`` to unit norm (eq. 6). Raises ``ValueError`` for a zero or non-finite input."""
    e = as_array("eps", eps, (4,))
    n = float(np.sqrt(e @ e))
    if n < 1e-12:
        raise ValueError("eps: zero quaternion cannot be normalised")
    return e / n


def canonical(eps: ArrayLike) -> np.ndarray:
    """Return the representative with ``ε4 ≥ 0`` (the paper's uniqueness rule, after eq. 8)."""
    e = as_unit_quaternion("eps", eps)
    return -e if e[3] < 0.0 else e


def from_axis_angle(axis: ArrayLike, theta_rad: float) -> np.ndarray:
    """Euler parameters of a rotation by ``theta_rad`` about ``axis`` (eqs. 1-4)."""
    k = as_array("axis", axis, (3,))
    n = float(np.sqrt(k @ k))
    if n < 1e-12:
        raise ValueError("axis: zero vector")
    half = 0.5 * float(as_array("theta_rad", theta_rad, ()))
    return np.concatenate([k / n * math.sin(half), [math.cos(half)]])


def to_matrix(eps: ArrayLike) -> np.ndarray:
    """Rotation matrix of ``eps``, eq. (9) (equivalently eq. 5):

    ``R = (ε4² − ε̂ᵀε̂) I + 2 ε̂ε̂ᵀ + 2 ε4 [ε̂]×``
    """
    e = as_unit_quaternion("eps", eps)
    v, w = e[:3], e[3]
    return (w * w - v @ v) * np.eye(3) + 2.0 * np.outer(v, v) + 2.0 * w * _skew(v)


def from_matrix(R: ArrayLike) -> np.ndarray:
    """Euler parameters of a rotation matrix, with ``ε4 ≥ 0``; robust for every rotation.

    Shepperd's method: of the four candidates ``4ε_i² = 1 ± ...`` the largest is taken as the
    pivot, so that no division by a small number happens (180° rotations included).
    ``R`` must be a proper rotation to within :data:`ROTATION_TOLERANCE` (single-precision
    matrices from pybullet pass); a scaled, skewed or reflecting matrix raises ``ValueError``.
    """
    return from_matrix_unchecked(_as_rotation("R", R))


def from_matrix_unchecked(m: np.ndarray) -> np.ndarray:
    """:func:`from_matrix` without the input check, for matrices known to be rotations
    (products of rotations computed by this package: FK, mappings)."""
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = m.ravel().tolist()
    tr = m00 + m11 + m22
    if tr >= m00 and tr >= m11 and tr >= m22:
        w = 0.5 * math.sqrt(max(1.0 + tr, 0.0))
        f = 0.25 / w
        x, y, z = (m21 - m12) * f, (m02 - m20) * f, (m10 - m01) * f
    elif m00 >= m11 and m00 >= m22:
        x = 0.5 * math.sqrt(max(1.0 + m00 - m11 - m22, 0.0))
        f = 0.25 / x
        y, z, w = (m10 + m01) * f, (m20 + m02) * f, (m21 - m12) * f
    elif m11 >= m22:
        y = 0.5 * math.sqrt(max(1.0 + m11 - m22 - m00, 0.0))
        f = 0.25 / y
        z, x, w = (m21 + m12) * f, (m01 + m10) * f, (m02 - m20) * f
    else:
        z = 0.5 * math.sqrt(max(1.0 + m22 - m00 - m11, 0.0))
        f = 0.25 / z
        x, y, w = (m02 + m20) * f, (m12 + m21) * f, (m10 - m01) * f
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if w < 0.0:
        n = -n
    return np.array([x / n, y / n, z / n, w / n])


def _as_rotation(name: str, value: ArrayLike) -> np.ndarray:
    m = as_array(name, value, (3, 3))
    err = float(np.max(np.abs(m.T @ m - np.eye(3))))
    if err > ROTATION_TOLERANCE or abs(float(np.linalg.det(m)) - 1.0) > ROTATION_TOLERANCE:
        raise ValueError(f"{name}: not a rotation matrix (|RᵀR − I| = {err:.3g})")
    return m


def multiply(eps_a: ArrayLike, eps_b: ArrayLike) -> np.ndarray:
    """Composition: ``to_matrix(multiply(a, b)) == to_matrix(a) @ to_matrix(b)`` (Hamilton)."""
    a = as_unit_quaternion("eps_a", eps_a)
    b = as_unit_quaternion("eps_b", eps_b)
    va, wa, vb, wb = a[:3], a[3], b[:3], b[3]
    v = wa * vb + wb * va + np.cross(va, vb)
    return np.concatenate([v, [wa * wb - va @ vb]])


def inverse(eps: ArrayLike) -> np.ndarray:
    """Inverse rotation (the conjugate): ``to_matrix(inverse(e)) == to_matrix(e).T`` (eq. 10)."""
    e = as_unit_quaternion("eps", eps)
    return np.concatenate([-e[:3], e[3:]])


def relative(eps_m: ArrayLike, eps_s: ArrayLike) -> FloatArray:
    """Relative orientation of {S} seen from {M}, eqs. (14)-(16) with the errata:

    ``δε̂ = ε_M4 ε̂_S − ε_S4 ε̂_M − [ε̂_M]× ε̂_S``   (eq. 15, expressed in {M})
    ``δε4 = ε_M4 ε_S4 + ε̂_Mᵀ ε̂_S``               (eq. 16, corrected)

    These are the Euler parameters of ``R_Mᵀ R_S`` (eq. 14). The sign is *not* canonicalised:
    if the inputs are on opposite hemispheres δε4 < 0; use :func:`canonical` if needed.
    Returns ``[δε̂, δε4]``. The inputs are validated (unit norm), then
    :func:`relative_unchecked` computes the formula.
    """
    m = as_unit_quaternion("eps_m", eps_m)
    s = as_unit_quaternion("eps_s", eps_s)
    return relative_unchecked(m, s)


def relative_unchecked(eps_m: FloatArray, eps_s: FloatArray) -> FloatArray:
    """Eqs. (15)-(16) of :func:`relative` on already validated unit quaternions (4,):
    the one implementation of δε, used by the controllers' tick
    (:func:`teleop_core.control.pose.relative_and_w`) and the summaries.

    ``δε̂ = ε_M4 ε̂_S − ε_S4 ε̂_M − ε̂_M × ε̂_S``, ``δε4 = ε_M4 ε_S4 + ε̂_Mᵀ ε̂_S``, written out
    in scalar arithmetic (the cross product's terms in ``np.cross``'s order).
    """
    x1, y1, z1, w1 = eps_m.tolist()
    x2, y2, z2, w2 = eps_s.tolist()
    return np.array(
        [
            w1 * x2 - w2 * x1 - (y1 * z2 - z1 * y2),
            w1 * y2 - w2 * y1 - (z1 * x2 - x1 * z2),
            w1 * z2 - w2 * z1 - (x1 * y2 - y1 * x2),
            w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2,
        ]
    )


def relative_batch(eps_m: FloatArray, eps_s: FloatArray) -> FloatArray:
    """:func:`relative_unchecked` row by row: ``(N, 4)`` × ``(N, 4)`` → ``(N, 4)``
    ``[δε̂, δε4]`` (eqs. 15-16), the same operations in the same order on each row (so each
    row equals the single-row result bit for bit). No validation, no canonicalisation."""
    m = np.asarray(eps_m, dtype=float)
    s = np.asarray(eps_s, dtype=float)
    if m.ndim != 2 or m.shape[1] != 4 or s.shape != m.shape:
        raise ValueError(f"eps_m, eps_s: expected two (N, 4) arrays, got {m.shape}, {s.shape}")
    x1, y1, z1, w1 = m.T
    x2, y2, z2, w2 = s.T
    return np.stack(
        [
            w1 * x2 - w2 * x1 - (y1 * z2 - z1 * y2),
            w1 * y2 - w2 * y1 - (z1 * x2 - x1 * z2),
            w1 * z2 - w2 * z1 - (x1 * y2 - y1 * x2),
            w1 * w2 + x1 * x2 + y1 * y2 + z1 * z2,
        ],
        axis=1,
    )


def w_matrix(eps_m: ArrayLike, eps_s: ArrayLike) -> np.ndarray:
    """The W matrix of eq. (44): ``d(δε̂)/dt = W (ω_S − ω_M)`` (eq. 43), ω in the base frame.

    ``W = ½ [ ε̂_S ε̂_Mᵀ + (ε_S4 I − [ε̂_S]×)(ε_M4 I − [ε̂_M]×) ]``
    """
    m = as_unit_quaternion("eps_m", eps_m)
    s = as_unit_quaternion("eps_s", eps_s)
    return _w_matrix(m, s)


def _w_matrix(m: np.ndarray, s: np.ndarray) -> np.ndarray:
    eye = np.eye(3)
    return 0.5 * (np.outer(s[:3], m[:3]) + (s[3] * eye - _skew(s)) @ (m[3] * eye - _skew(m)))


def rates(eps: ArrayLike, omega_base: ArrayLike) -> np.ndarray:
    """Euler-parameter rates ``[ε̂̇, ε̇4]`` for angular velocity ``omega_base`` in {A}:

    ``ε̇4 = −½ ε̂ᵀ ω``   (eq. 12),   ``ε̂̇ = ½ (ε4 I − [ε̂]×) ω``   (eq. 13)
    """
    e = as_unit_quaternion("eps", eps)
    w = as_array("omega_base", omega_base, (3,))
    v = e[:3]
    dv = 0.5 * (e[3] * w - np.cross(v, w))
    return np.array([dv[0], dv[1], dv[2], -0.5 * (v @ w)])


def angle(eps: ArrayLike) -> float:
    """Rotation angle in [0, π] of ``eps`` (q and −q give the same angle)."""
    e = as_unit_quaternion("eps", eps)
    return 2.0 * math.atan2(float(np.sqrt(e[:3] @ e[:3])), abs(float(e[3])))
