"""The virtual walls in the 3D view: each forbidden zone and its margin band, static.

Zones live in the common frame (the slave's base frame), so they are logged under the
slave's environment entity: boxes and spheres as translucent red solids with a wireframe of
the margin band around them; a half-space as a 0.8 m square plate on its boundary plane.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from dashboards.recorder import paths

__all__ = ["log_zones"]

_ZONE = (220, 40, 40, 90)
_BAND = (220, 40, 40, 200)
_PLATE_HALF_M = 0.4


def _plate_quaternion(normal) -> list[float]:
    """Scalar-last quaternion turning +z onto ``normal``."""
    z = np.array([0.0, 0.0, 1.0])
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    axis, c = np.cross(z, n), float(z @ n)
    if np.linalg.norm(axis) < 1e-12:
        return [0.0, 0.0, 0.0, 1.0] if c > 0 else [1.0, 0.0, 0.0, 0.0]
    half = 0.5 * np.arccos(np.clip(c, -1.0, 1.0))
    axis = axis / np.linalg.norm(axis)
    return [*(np.sin(half) * axis).tolist(), float(np.cos(half))]


def _archetypes(zone: dict, margin: float) -> list[tuple[str, object]]:
    kind = zone["kind"]
    if kind == "box":
        q = [rr.Quaternion(xyzw=zone["quaternion_base_box"])]
        half = np.asarray(zone["half_extents_m"])
        return [("zone", rr.Boxes3D(centers=[zone["center_m"]], half_sizes=[half],
                                    quaternions=q, colors=[_ZONE], fill_mode="solid")),
                ("band", rr.Boxes3D(centers=[zone["center_m"]], half_sizes=[half + margin],
                                    quaternions=q, colors=[_BAND]))]
    if kind == "sphere":
        r = zone["radius_m"]
        return [("zone", rr.Ellipsoids3D(centers=[zone["center_m"]], half_sizes=[[r] * 3],
                                         colors=[_ZONE], fill_mode="solid")),
                ("band", rr.Ellipsoids3D(centers=[zone["center_m"]],
                                         half_sizes=[[r + margin] * 3], colors=[_BAND]))]
    q = [rr.Quaternion(xyzw=_plate_quaternion(zone["normal"]))]
    n = np.asarray(zone["normal"], dtype=float)
    n = n / np.linalg.norm(n)
    plate = [_PLATE_HALF_M, _PLATE_HALF_M, 0.002]
    return [("zone", rr.Boxes3D(centers=[zone["point_m"]], half_sizes=[plate], quaternions=q,
                                colors=[_ZONE], fill_mode="solid")),
            ("band", rr.Boxes3D(centers=[np.asarray(zone["point_m"]) + margin * n],
                                half_sizes=[plate], quaternions=q, colors=[_BAND]))]


def log_zones(rec: rr.RecordingStream, zones) -> int:
    """Log every zone of a :class:`teleop_core.zones.ZoneSet`; returns how many."""
    described = zones.describe()
    for i, zone in enumerate(described["zones"]):
        for part, archetype in _archetypes(zone, described["margin_m"]):
            rec.log(f"{paths.ENVIRONMENT}/zones/{i}_{zone['kind']}/{part}", archetype,
                    static=True)
    return len(described["zones"])
