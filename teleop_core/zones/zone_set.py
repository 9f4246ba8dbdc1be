"""A set of forbidden zones with the gains of one side: distance, repelling force, projection.

Each zone ``i`` (signed distance ``d_i``, outward normal ``n_i``, see
:mod:`teleop_core.zones.base`) gets a band of width ``margin`` outside its surface. Inside the
band the point feels the potential

    ``U_i(p) = ½ k (margin − d_i(p))²``  for ``d_i < margin``, 0 otherwise,

which is C¹ at the band's edge (both ``U_i`` and its gradient vanish there). The force is

    ``F = Σ_i [ k (margin − d_i) n_i − b min(v·n_i, 0) n_i ]``  over zones with ``d_i < margin``,

in the common frame: the spring part is ``−∇U`` (since ``∇d_i = n_i``), pushes outwards and
grows linearly with the penetration into the band; the damping part only acts on the velocity
component *towards* the zone (``v·n < 0``), so it brakes the approach but does not make the wall
sticky on the way out. Overlapping bands add. Inside a box the normal switches faces across the
medial planes, so there ``F`` changes direction (``U`` stays continuous).

The master renders ``F`` with its (soft) gains so the operator feels the wall; the slave uses
:meth:`ZoneSet.project` on its target and ``F`` with stiff gains as a backup.

Per-tick methods (:meth:`distance`, :meth:`potential_force`, :meth:`potential_energy`,
:meth:`penetration`, :meth:`project`) do no validation: pass float64 arrays of shape (3,).
Construction checks everything.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from teleop_core._types import FloatArray
from teleop_core.zones import projection
from teleop_core.zones.base import Point, Zone, as_xyz

__all__ = ["ZoneSet"]


def _non_negative(name: str, value: float) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: not a number ({exc})") from None
    if not math.isfinite(x) or x < 0.0:
        raise ValueError(f"{name}: must be a finite number >= 0, got {value!r}")
    return x


@dataclass(frozen=True)
class ZoneSet:
    """Immutable zones plus the band width and the gains of one side.

    ``margin_m`` ≥ 0 is the band width (0: force only inside the zones themselves),
    ``stiffness_n_per_m`` is k and ``damping_n_s_per_m`` is b of the module docstring.
    """

    zones: tuple[Zone, ...]
    margin_m: float
    stiffness_n_per_m: float
    damping_n_s_per_m: float

    def __post_init__(self) -> None:
        try:
            zones = tuple(self.zones)
        except TypeError:
            raise ValueError("zones: not a sequence of Zone") from None
        for i, zone in enumerate(zones):
            if not isinstance(zone, Zone):
                raise ValueError(f"zones[{i}]: not a Zone ({type(zone).__name__})")
        object.__setattr__(self, "zones", zones)
        for name in ("margin_m", "stiffness_n_per_m", "damping_n_s_per_m"):
            object.__setattr__(self, name, _non_negative(name, getattr(self, name)))

    def distance(self, p: Point) -> tuple[float, int]:
        """``(d_min, index)``: the smallest signed distance and its zone (``(inf, -1)`` if none)."""
        x, y, z = as_xyz(p)
        best, index = math.inf, -1
        for i, zone in enumerate(self.zones):
            d = zone.distance_normal(x, y, z)[0]
            if d < best:
                best, index = d, i
        return best, index

    def penetration(self, p: Point) -> float:
        """``max(0, margin − d_min)``: how deep ``p`` is inside the nearest band (metres)."""
        return max(0.0, self.margin_m - self.distance(p)[0])

    def potential_energy(self, p: Point) -> float:
        """``U(p) = Σ ½ k (margin − d_i)²`` over the bands containing ``p`` (joules)."""
        x, y, z = as_xyz(p)
        m, total = self.margin_m, 0.0
        for zone in self.zones:
            s = m - zone.distance_normal(x, y, z)[0]
            if s > 0.0:
                total += s * s
        return 0.5 * self.stiffness_n_per_m * total

    def potential_force(self, p: Point, v: Point) -> np.ndarray:
        """Repelling force (N, common frame) at ``p`` moving with velocity ``v`` (m/s).

        ``Σ k (margin − d) n − b min(v·n, 0) n`` over the bands containing ``p``; zero outside
        every band. With ``b = 0`` this is ``−∇U`` (:meth:`potential_energy`).
        """
        x, y, z = as_xyz(p)
        vx, vy, vz = as_xyz(v)
        m, k, b = self.margin_m, self.stiffness_n_per_m, self.damping_n_s_per_m
        fx = fy = fz = 0.0
        for zone in self.zones:
            d, nx, ny, nz = zone.distance_normal(x, y, z)
            if d < m:
                vn = vx * nx + vy * ny + vz * nz
                mag = k * (m - d) - (b * vn if vn < 0.0 else 0.0)
                fx += mag * nx
                fy += mag * ny
                fz += mag * nz
        return np.array([fx, fy, fz])

    def project(self, p: FloatArray) -> tuple[np.ndarray, bool]:
        """``(p', moved)``: a point at ``d ≥ margin`` from every zone, closest or near-closest
        to ``p``; ``p`` itself (the same object, ``moved`` False) when already outside every
        band. See :func:`teleop_core.zones.projection.project` for the bounded steps; when the
        zones leave no escape nearby ``p'`` is only the least-penetrating candidate: use
        :meth:`project_full` to see its ``feasible`` flag."""
        result = projection.project(self.zones, self.margin_m, p)
        return result.point, result.moved

    def project_full(self, p: FloatArray) -> projection.Projection:
        """:meth:`project` with the ``feasible`` flag and the method that produced the point."""
        return projection.project(self.zones, self.margin_m, p)

    def describe(self) -> dict:
        """Plain data for a dashboard: the margin and each zone's :meth:`Zone.describe`."""
        return {"margin_m": self.margin_m, "zones": [zone.describe() for zone in self.zones]}
