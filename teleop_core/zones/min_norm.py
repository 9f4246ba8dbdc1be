"""Closest point to ``p`` of a polyhedron ``{y : a_j·y ≥ b_j}`` in 3-D, plain float arithmetic.

This is the small quadratic programme solved by :mod:`teleop_core.zones.projection` (one row
per zone, so a handful of rows). It enumerates active sets by increasing size: in 3-D at most
three linearly independent planes are active at the optimum (Carathéodory), and for a strictly
convex problem the first subset ``S`` whose KKT point

    ``y = p + Σ_{j∈S} λ_j a_j``,  ``a_i·y = b_i`` (i ∈ S),  ``λ ≥ 0``,  all rows satisfied

is *the* optimum. For |S| = 3 the planes are solved with the reciprocal basis
``c_1 = (a_2 × a_3)/det`` etc.: ``y − p = Σ r_i c_i`` and ``λ_i = c_i·(y − p)``.
Rows must be unit normals. Subsets of (nearly) parallel planes are skipped: |S| = 2 with
``1 − (a_1·a_2)² < 1e-10``, |S| = 3 with ``|det| < 1e-5``.
"""

from __future__ import annotations

import itertools
from typing import cast

from teleop_core.zones.base import Vec3

__all__ = ["Row", "min_norm_point"]

#: One constraint ``a·y ≥ b`` as ``(a, b)`` with ``a`` a unit 3-vector.
Row = tuple[Vec3, float]

#: A point satisfies a row when ``a·y − b ≥ −ROW_TOL``.
ROW_TOL = 1e-12
_MIN_GRAM = 1e-10
_MIN_DET = 1e-5


def _dot(a: Vec3, b: Vec3) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _step(r: list[float], rows: list[Row], subset: tuple[int, ...]) -> tuple[Vec3, bool] | None:
    """``(y − p, λ ≥ 0)`` for the planes of ``subset`` all active, or ``None`` if degenerate."""
    if len(subset) == 1:
        (i,) = subset
        (a, _), lam = rows[i], r[i]
        return (lam * a[0], lam * a[1], lam * a[2]), lam >= 0.0
    if len(subset) == 2:
        i, j = subset
        a, c = rows[i][0], rows[j][0]
        g = _dot(a, c)
        det = 1.0 - g * g
        if det < _MIN_GRAM:
            return None
        li, lj = (r[i] - g * r[j]) / det, (r[j] - g * r[i]) / det
        step = cast(Vec3, tuple(li * a[k] + lj * c[k] for k in range(3)))
        return step, li >= 0.0 and lj >= 0.0
    i, j, k = subset
    a1, a2, a3 = rows[i][0], rows[j][0], rows[k][0]
    c1, c2, c3 = _cross(a2, a3), _cross(a3, a1), _cross(a1, a2)
    det = _dot(a1, c1)
    if abs(det) < _MIN_DET:
        return None
    ri, rj, rk = r[i] / det, r[j] / det, r[k] / det
    step = cast(Vec3, tuple(ri * c1[m] + rj * c2[m] + rk * c3[m] for m in range(3)))
    lams = (_dot(c1, step) / det, _dot(c2, step) / det, _dot(c3, step) / det)
    return step, min(lams) >= 0.0


def min_norm_point(p: Vec3, rows: list[Row]) -> Vec3 | None:
    """``argmin |y − p|`` subject to ``a·y ≥ b`` for every ``(a, b)`` in ``rows``, or ``None``
    when no subset of at most three planes gives a feasible KKT point (empty polyhedron, or
    one whose optimum only degenerate subsets describe)."""
    r = [b - _dot(a, p) for a, b in rows]
    if not r or max(r) <= 0.0:
        return p
    for size in range(1, min(len(rows), 3) + 1):
        for subset in itertools.combinations(range(len(rows)), size):
            if max(r[i] for i in subset) <= 0.0:
                continue
            solved = _step(r, rows, subset)
            if solved is None or not solved[1]:
                continue
            s = solved[0]
            y = (p[0] + s[0], p[1] + s[1], p[2] + s[2])
            if all(_dot(a, y) - b >= -ROW_TOL for a, b in rows):
                return y
    return None
