"""The forbidden-zone interface: a signed distance, its gradient and a ray query.

A zone is a closed region of the *common frame* (the slave's base frame, metres) that neither
the slave's tool point nor the master's mapped tool point should enter. Every zone here is
**convex**, so its signed distance ``d`` is a convex function of the point:

* ``d(p) < 0`` inside the zone, ``d(p) = 0`` on its boundary, ``d(p) > 0`` outside;
* ``|∇d| = 1`` wherever ``d`` is differentiable; :meth:`Zone.outward_normal` returns the
  gradient there, and elsewhere (edges and corners of a box seen from inside, the centre of a
  sphere) one fixed, documented subgradient of unit length. Outside a convex zone ``d`` is C¹.

Convexity matters for :class:`~teleop_core.zones.zone_set.ZoneSet.project`: for any subgradient
``n`` at ``x``, ``d(y) ≥ d(x) + n·(y − x)`` for every ``y``, so the half-space
``d(x) + n·(y − x) ≥ margin`` is a *conservative* linear model of ``d(y) ≥ margin``.

Construction is checked (a wrongly shaped or non-finite array, a non-positive size or a zero
normal raises ``ValueError`` naming the argument). The per-tick methods are not: they expect a
float64 array of shape (3,) (or any sequence of three floats) and do plain float arithmetic.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from teleop_core._types import ArrayLike, FloatArray
from teleop_core._validate import as_array

__all__ = ["Vec3", "Zone", "as_vec3", "as_xyz"]

#: Three floats: a point or a vector in the common frame.
Vec3 = tuple[float, float, float]
#: A point or vector given to the per-tick (unchecked) zone functions: an array or 3 floats.
Point = FloatArray | Sequence[float]

#: A normal shorter than this (before normalisation) is rejected as zero.
MIN_NORMAL_NORM = 1e-9


def as_vec3(name: str, value: ArrayLike) -> Vec3:
    """Checked: ``value`` as three finite floats; ``ValueError`` naming ``name`` otherwise."""
    a = as_array(name, value, (3,))
    return (float(a[0]), float(a[1]), float(a[2]))


def as_positive_vec3(name: str, value: ArrayLike) -> Vec3:
    """Checked: three finite floats, each > 0."""
    v = as_vec3(name, value)
    if min(v) <= 0.0:
        raise ValueError(f"{name}: every component must be positive, got {v}")
    return v


def as_positive(name: str, value: float) -> float:
    """Checked: one finite float > 0."""
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not a number ({exc})") from None
    if not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name}: must be a finite positive number, got {value!r}")
    return x


def as_unit_vec3(name: str, value: ArrayLike) -> Vec3:
    """Checked: a non-zero finite 3-vector, returned normalised."""
    x, y, z = as_vec3(name, value)
    norm = math.hypot(x, y, z)
    if norm < MIN_NORMAL_NORM:
        raise ValueError(f"{name}: zero vector (norm {norm:.3g}) has no direction")
    return (x / norm, y / norm, z / norm)


#: Vectors shorter than this are rescaled by a power of two before normalising (subnormals).
_TINY_NORM = 1e-150
_SCALE_UP = 2.0**600


def norm_and_unit(x: float, y: float, z: float) -> tuple[float, float, float, float]:
    """``(|v|, v/|v|)`` for a non-zero ``v``, a unit vector even for subnormal components."""
    norm = math.hypot(x, y, z)
    if norm < _TINY_NORM:
        x, y, z = x * _SCALE_UP, y * _SCALE_UP, z * _SCALE_UP
        scaled = math.hypot(x, y, z)
        return norm, x / scaled, y / scaled, z / scaled
    return norm, x / norm, y / norm, z / norm


def as_xyz(p: Point) -> Sequence[float]:
    """Unchecked, for the per-tick path: the three coordinates of ``p`` as Python floats."""
    return p.tolist() if isinstance(p, np.ndarray) else p


@dataclass(frozen=True)
class Zone(ABC):
    """A convex forbidden region of the common frame (see the module docstring)."""

    #: The ``kind`` tag used by :mod:`teleop_core.zones.config` and :meth:`describe`.
    kind: ClassVar[str] = ""

    @abstractmethod
    def distance_normal(self, x: float, y: float, z: float) -> tuple[float, float, float, float]:
        """The per-tick kernel: ``(d, nx, ny, nz)``, signed distance and outward unit normal."""

    @abstractmethod
    def ray_interval(self, origin: Vec3, direction: Vec3, margin: float) -> tuple[float, float]:
        """Open interval ``(t0, t1)`` of ``t`` for which ``origin + t·direction`` may lie
        closer than ``margin`` to the zone (``direction`` a unit vector). It contains every such
        ``t`` and may be slightly larger (conservative); ``t0 ≥ t1`` means none."""

    @abstractmethod
    def describe(self) -> dict:
        """Plain-data geometry (lists of floats) for a dashboard; always has ``"kind"``."""

    def signed_distance(self, p: Point) -> float:
        """Signed distance of ``p`` in metres: negative inside, positive outside."""
        x, y, z = as_xyz(p)
        return self.distance_normal(x, y, z)[0]

    def outward_normal(self, p: Point) -> np.ndarray:
        """Unit gradient of :meth:`signed_distance` (a fixed subgradient where it has none)."""
        x, y, z = as_xyz(p)
        _, nx, ny, nz = self.distance_normal(x, y, z)
        return np.array([nx, ny, nz])

    def project_out(self, p: Point, margin: float) -> np.ndarray:
        """The point closest to ``p`` with ``d ≥ margin`` (``p`` moved along the normal).

        Exact for every convex zone: outside, moving along ``n`` keeps the closest point of
        the zone; inside, ``d`` is 1-Lipschitz so no point nearer than ``margin − d`` can
        reach the band's edge, and the normal path does. Points already at ``d ≥ margin`` are
        returned unchanged (as a new array).
        """
        x, y, z = as_xyz(p)
        d, nx, ny, nz = self.distance_normal(x, y, z)
        s = max(margin - d, 0.0)
        return np.array([x + s * nx, y + s * ny, z + s * nz])
