"""Scripted operators: what the simulated hand wants, tick by tick (named motions).

A motion is what the operator's hand does (``teleop demo --motion NAME``, ``run.motion``);
a fault scenario (services/scenario, ``teleop scenario run``) names the motion it runs.

Each motion is a sequence of :class:`Segment` s. Targets are written in the **common frame**
(the slave's workspace, where the wall is) as offsets from the start pose: an operator script
says "move 12 cm toward the wall and push", whatever the master's size. The master site maps
them back into the master's workspace (``WorkspaceMapping.unmap_pose``) before the hand model
(eq. 48) pulls the master's handle toward them.

Each segment moves from where the previous one ended to ``to_offset_m``/``to_rotvec_rad``
with a minimum-jerk profile, optionally adds a circle (``orbit_radius_m`` in the plane
spanned by ``orbit_axes``) with a smooth envelope, and labels its ticks with ``phase``:
``free`` (tracking metrics), ``approach``, ``hold`` (steady contact: force-reflection
metric), ``release`` (the hand has let go: the Lyapunov check), ``settle``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["MOTIONS", "Motion", "OperatorTarget", "Segment", "get_motion"]

PHASES = ("free", "approach", "hold", "release", "settle")


@dataclass(frozen=True)
class Segment:
    """One piece of an operator script (durations in s, offsets in m and rad, common frame)."""

    duration_s: float
    to_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    to_rotvec_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    grip: float = 1.0
    phase: str = "free"
    orbit_radius_m: float = 0.0
    orbit_hz: float = 0.0
    orbit_axes: tuple[int, int] = (1, 2)
    #: The operator holds the master's clutch button through this segment (the slave holds
    #: while the master is re-positioned; the mapping is re-indexed at release).
    clutch: bool = False

    def __post_init__(self) -> None:
        if not self.duration_s > 0.0:
            raise ValueError(f"duration_s: must be > 0, got {self.duration_s}")
        if self.phase not in PHASES:
            raise ValueError(f"phase: must be one of {PHASES}, got {self.phase!r}")
        if not 0.0 <= self.grip <= 1.0:
            raise ValueError(f"grip: must be in [0, 1], got {self.grip}")


@dataclass(frozen=True)
class OperatorTarget:
    """The hand's target at one instant: offsets from the start pose in the common frame."""

    offset_m: np.ndarray
    rotvec_rad: np.ndarray
    grip: float
    phase: str
    clutch: bool = False


def _min_jerk(tau: float) -> float:
    return tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau)


@dataclass(frozen=True)
class Motion:
    """A named operator script; ``target(t_s)`` is deterministic and pure."""

    name: str
    description: str
    segments: tuple[Segment, ...]

    @property
    def duration_s(self) -> float:
        return sum(s.duration_s for s in self.segments)

    def ticks(self, period_s: float) -> int:
        return round(self.duration_s / period_s)

    def __post_init__(self) -> None:
        # Each segment's start time and end points, once (target() runs every tick).
        table, t0 = [], 0.0
        start_p, start_r = np.zeros(3), np.zeros(3)
        for seg in self.segments:
            end_p, end_r = np.array(seg.to_offset_m), np.array(seg.to_rotvec_rad)
            table.append((t0, seg, start_p, end_p - start_p, start_r, end_r - start_r))
            start_p, start_r, t0 = end_p, end_r, t0 + seg.duration_s
        object.__setattr__(self, "_table", tuple(table))

    def target(self, t_s: float) -> OperatorTarget:
        last = self._table[-1]
        for row in self._table:
            t0, seg, start_p, delta_p, start_r, delta_r = row
            if t_s < t0 + seg.duration_s or row is last:
                tau = min(max((t_s - t0) / seg.duration_s, 0.0), 1.0)
                s = _min_jerk(tau)
                p = start_p + s * delta_p
                if seg.orbit_radius_m > 0.0:
                    p = p + _orbit(seg, t_s - t0, tau)
                r = start_r + s * delta_r
                return OperatorTarget(p, r, seg.grip, seg.phase, seg.clutch)
        raise AssertionError("unreachable")

    def phases(self, period_s: float) -> np.ndarray:
        """The phase label of every tick (array of str)."""
        return np.array([self.target(k * period_s).phase for k in range(self.ticks(period_s))])


def _orbit(seg: Segment, t_s: float, tau: float) -> np.ndarray:
    """A circle that starts and ends at the centre: envelope sin²(πτ) times a rotating vector."""
    env = math.sin(math.pi * tau) ** 2
    w = 2.0 * math.pi * seg.orbit_hz * t_s
    out = np.zeros(3)
    out[seg.orbit_axes[0]] = seg.orbit_radius_m * env * math.sin(w)
    out[seg.orbit_axes[1]] = seg.orbit_radius_m * env * (1.0 - math.cos(w))
    return out


#: Distance (m, common frame, +x) from the start pose to the wall is set by the slave site's
#: environment; the scripts push this far so that the hand spring is loaded in contact.
PUSH_M = 0.15

_FREE = (
    Segment(1.0, phase="settle"),
    Segment(6.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), orbit_radius_m=0.075, orbit_hz=0.4),
    Segment(2.0, (0.03, 0.04, -0.03), (0.15, -0.2, 0.25)),
    Segment(2.0, (-0.03, -0.04, 0.03), (-0.2, 0.15, -0.2)),
    Segment(1.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
)
_CONTACT = (
    Segment(1.0, phase="settle"),
    Segment(2.5, (PUSH_M, 0.0, 0.0), phase="approach"),
    Segment(1.0, (PUSH_M, 0.0, 0.0), phase="approach"),
    Segment(2.5, (PUSH_M, 0.0, 0.0), phase="hold"),
)
_RELEASE = (
    Segment(1.0, phase="settle"),
    Segment(1.5, (0.06, 0.05, 0.0), (0.0, 0.2, 0.0)),
    Segment(0.4, (0.10, 0.08, 0.02), (0.0, 0.3, 0.0), phase="free"),
    Segment(3.0, (0.10, 0.08, 0.02), (0.0, 0.3, 0.0), grip=0.0, phase="release"),
)

MOTIONS: dict[str, Motion] = {
    s.name: s
    for s in (
        Motion("free_space", "free-space moves with orientation changes (~0.1 m/s)", _FREE),
        Motion("wall_contact", "move to the wall, push and hold", _CONTACT),
        Motion("release", "move, then let go while moving: the system comes to rest", _RELEASE),
        Motion(
            "fig1_rotation",
            "rotation about x starting at the identity (the paper's Fig. 1)",
            (
                Segment(0.5, phase="settle"),
                Segment(2.0, (0.0, 0.0, 0.0), (0.5, 0.0, 0.0)),
                Segment(2.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
            ),
        ),
        Motion(
            "clutch",
            "push 6 cm, clutch and bring the master back, release and push 6 cm again",
            (
                Segment(0.5, phase="settle"),
                Segment(1.5, (0.0, 0.06, 0.0)),
                Segment(0.5, (0.0, 0.06, 0.0)),
                Segment(1.5, (0.0, 0.0, 0.0), clutch=True),
                Segment(0.5, (0.0, 0.0, 0.0), clutch=True),
                Segment(0.5, (0.0, 0.0, 0.0)),
                Segment(1.5, (0.0, 0.06, 0.0)),
                Segment(0.5, (0.0, 0.06, 0.0)),
            ),
        ),
        Motion(
            "demo",
            "free space, contact with the wall and holding, back off, let go (~11.5 s)",
            (
                Segment(0.5, phase="settle"),
                Segment(3.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), orbit_radius_m=0.06,
                        orbit_hz=0.33),
                Segment(2.0, (PUSH_M, 0.0, 0.0), phase="approach"),
                Segment(0.5, (PUSH_M, 0.0, 0.0), phase="approach"),
                Segment(2.0, (PUSH_M, 0.0, 0.0), phase="hold"),
                Segment(1.5, (0.02, 0.0, 0.02), phase="approach"),
                Segment(2.0, (0.02, 0.0, 0.02), grip=0.0, phase="release"),
            ),
        ),
    )
}


def get_motion(name: str) -> Motion:
    """The motion called ``name``; ``ValueError`` listing the known names otherwise."""
    try:
        return MOTIONS[name]
    except KeyError:
        raise ValueError(f"motion: unknown {name!r}; known: {sorted(MOTIONS)}") from None
