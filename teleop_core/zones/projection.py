"""Moving a point out of the margin bands of several convex zones (``ZoneSet.project``).

Problem: find ``y`` near ``p`` with ``d_i(y) ≥ margin`` for every zone ``i``. Each ``d_i`` is
convex, so each allowed set is the *complement* of a convex set and their intersection is not
convex; an exact closest point is not cheap in general. What is cheap and safe is the linear
model ``d_i(x) + n_i·(y − x) ≥ margin`` at any point ``x``: it is a lower bound of ``d_i(y)``
(convexity), so a point satisfying the models satisfies the zones. The steps, all bounded:

1. **Sequential linearisation** (at most ``len(zones)`` small QPs): every zone violated at the
   current point gets its model there; the next point is the closest point to ``p`` satisfying
   all models so far (:func:`~teleop_core.zones.min_norm.min_norm_point`). A model, once
   added, holds for every later point, so each round adds at least one new zone and the loop
   ends. With one zone in play this is the exact projection ``p + (margin − d) n``; with
   half-spaces only it is the exact closest point. It fails when the models contradict (e.g.
   a point inside a box standing on a floor, whose nearest face is the bottom one).
2. **Ray escape** (only if 1 failed): along each of 26 fixed directions and the zones' normals,
   the first ``t ≥ 0`` at which ``p + t u`` leaves every band, from each zone's
   :meth:`~teleop_core.zones.base.Zone.ray_interval`; the shortest escape wins.
3. **Polish** (at most :data:`POLISH_STEPS` QPs, when more than one zone was involved): all zones
   are linearised at the feasible point found and the closest point to ``p`` satisfying those
   models replaces it. Every step stays feasible and never moves away from ``p``.

If 1 and 2 both fail (the zones leave no escape nearby: two facing half-spaces closer than
``2·margin``), the result is the candidate with the least penetration (``p``, the single-zone
projections, the points of step 1) and ``feasible`` is False.
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple, cast

import numpy as np

from teleop_core._types import FloatArray
from teleop_core.zones.base import Vec3, Zone
from teleop_core.zones.min_norm import Row, min_norm_point

__all__ = ["FEASIBLE_TOL_M", "POLISH_STEPS", "Projection", "project"]

#: A point is outside a band when ``d ≥ margin − FEASIBLE_TOL_M``.
FEASIBLE_TOL_M = 1e-10
#: Models are solved for ``margin + SLACK_M`` so that round-off lands outside, not inside.
SLACK_M = 1e-12
#: Upper bound on the polishing QPs of step 3.
POLISH_STEPS = 3
_LATTICE: tuple[Vec3, ...] = cast("tuple[Vec3, ...]", tuple(
    tuple(c / math.sqrt(i * i + j * j + k * k) for c in (i, j, k))
    for i, j, k in itertools.product((-1, 0, 1), repeat=3)
    if (i, j, k) != (0, 0, 0)
))

Eval = tuple[float, float, float, float]


class Projection(NamedTuple):
    """Result of :func:`project`: ``method`` is "none", "linearised", "ray" or "best_effort"."""

    point: np.ndarray
    moved: bool
    feasible: bool
    method: str


def _evaluate(zones: tuple[Zone, ...], x: Vec3) -> list[Eval]:
    return [zone.distance_normal(x[0], x[1], x[2]) for zone in zones]


def _model(x: Vec3, e: Eval, margin: float) -> Row:
    """Row of ``d(x) + n·(y − x) ≥ margin + SLACK_M``."""
    d, nx, ny, nz = e
    return (nx, ny, nz), margin + SLACK_M - d + nx * x[0] + ny * x[1] + nz * x[2]


def _feasible(evals: list[Eval], margin: float) -> bool:
    return min(e[0] for e in evals) >= margin - FEASIBLE_TOL_M


def _linearised(zones: tuple[Zone, ...], margin: float, p: Vec3, evals: list[Eval],
                tried: list[Vec3]) -> tuple[Vec3 | None, int]:
    """Step 1: sequential linearisation from ``p``: ``(feasible point or None, models used)``."""
    rows: dict[int, Row] = {}
    x = p
    for _ in range(len(zones)):
        for i, e in enumerate(evals):
            if e[0] < margin - FEASIBLE_TOL_M:
                rows[i] = _model(x, e, margin)
        y = min_norm_point(p, list(rows.values()))
        if y is None:
            return None, len(rows)
        x, evals = y, _evaluate(zones, y)
        tried.append(x)
        if _feasible(evals, margin):
            return x, len(rows)
    return None, len(rows)


def _escape_length(zones: tuple[Zone, ...], margin: float, origin: Vec3, u: Vec3) -> float:
    """First ``t ≥ 0`` outside every zone's :meth:`Zone.ray_interval` (``inf``: none)."""
    intervals = [zone.ray_interval(origin, u, margin) for zone in zones]
    intervals = [(t0, t1) for t0, t1 in intervals if t0 < t1]
    t = 0.0
    for _ in range(len(intervals) + 1):
        inside = [t1 for t0, t1 in intervals if t0 < t < t1]
        if not inside:
            return t
        t = max(inside)
        t += 1e-12 * (1.0 + t)
    return math.inf


def _ray(zones: tuple[Zone, ...], margin: float, p: Vec3, evals: list[Eval]) -> Vec3 | None:
    """Step 2: the shortest straight escape along the zones' normals and the lattice."""
    normals: list[Vec3] = [e[1:] for e in evals if e[0] < margin]
    best_t, best_u = math.inf, None
    for u in normals + list(_LATTICE):
        t = _escape_length(zones, margin, p, u)
        if t < best_t:
            best_t, best_u = t, u
    if best_u is None:
        return None
    y = cast(Vec3, tuple(pi + best_t * ui for pi, ui in zip(p, best_u, strict=True)))
    return y if _feasible(_evaluate(zones, y), margin) else None


def _polish(zones: tuple[Zone, ...], margin: float, p: Vec3, x: Vec3) -> Vec3:
    """Step 3: re-solve with every zone linearised at the feasible ``x``; keep improvements."""
    for _ in range(POLISH_STEPS):
        y = min_norm_point(p, [_model(x, e, margin) for e in _evaluate(zones, x)])
        if y is None or not _feasible(_evaluate(zones, y), margin):
            break
        gain = math.dist(x, p) - math.dist(y, p)
        x = y
        if gain < 1e-9:
            break
    return x


def _best_effort(zones: tuple[Zone, ...], margin: float, p: Vec3, evals: list[Eval],
                 tried: list[Vec3]) -> Vec3:
    """The candidate with the least penetration (then the nearest to ``p``)."""
    candidates = [p, *tried]
    candidates += [
        tuple(z.project_out(p, margin).tolist())
        for z, e in zip(zones, evals, strict=True)
        if e[0] < margin
    ]

    def badness(y: Vec3) -> tuple[float, float]:
        return (margin - min(e[0] for e in _evaluate(zones, y)), math.dist(y, p))

    return min(candidates, key=badness)


def project(zones: tuple[Zone, ...], margin: float, p: FloatArray) -> Projection:
    """Move ``p`` out of every zone's margin band (see the module docstring for the steps).

    Unchecked: ``p`` is a float64 array of shape (3,), returned as is when not moved.
    """
    xs = cast(Vec3, tuple(p.tolist()) if isinstance(p, np.ndarray) else tuple(map(float, p)))
    evals = _evaluate(zones, xs)
    if not zones or _feasible(evals, margin):
        return Projection(p, False, True, "none")
    tried: list[Vec3] = []
    x, n_models = _linearised(zones, margin, xs, evals, tried)
    method = "linearised"
    if x is None:
        x, method = _ray(zones, margin, xs, evals), "ray"
        if x is None:
            best = _best_effort(zones, margin, xs, evals, tried)
            return Projection(np.array(best), best != xs, False, "best_effort")
    if method == "ray" or n_models > 1:
        x = _polish(zones, margin, xs, x)
    return Projection(np.array(x), True, True, method)
