"""Hypothesis strategies shared by the tests of teleop_core.

Rotations are drawn from a mixture: uniformly random over SO(3) (Shoemake's method, so that
hypothesis can still shrink the three uniform numbers), near the identity (angles 1e-9 to 1e-3
rad, log-uniform), near a half turn (π − 1e-9 to π − 1e-3) and exactly a half turn (ε4 = 0
exactly). Quaternions are scalar-last ``[ε1, ε2, ε3, ε4]`` with a random overall sign, since
``ε`` and ``−ε`` are the same orientation and functions must cope with both.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import settings
from hypothesis import strategies as st

#: Settings for property tests: no deadline (the machine is shared; timing is not under test).
PROPERTY = settings(deadline=None, max_examples=150)

_unit = st.floats(0.0, 1.0, allow_nan=False, allow_infinity=False)
_log_small = st.floats(-9.0, -3.0, allow_nan=False, allow_infinity=False)


@st.composite
def unit_vectors(draw) -> np.ndarray:
    """Unit 3-vectors, uniform on the sphere (z uniform in [−1, 1], azimuth uniform)."""
    z = 2.0 * draw(_unit) - 1.0
    phi = 2.0 * math.pi * draw(_unit)
    r = math.sqrt(max(0.0, 1.0 - z * z))
    v = np.array([r * math.cos(phi), r * math.sin(phi), z])
    return v / np.linalg.norm(v)


@st.composite
def uniform_quaternions(draw) -> np.ndarray:
    """Uniformly distributed rotations over SO(3) (Shoemake 1992), scalar-last."""
    u1, u2, u3 = draw(_unit), draw(_unit), draw(_unit)
    a, b = math.sqrt(1.0 - u1), math.sqrt(u1)
    q = np.array(
        [
            a * math.sin(2 * math.pi * u2),
            a * math.cos(2 * math.pi * u2),
            b * math.sin(2 * math.pi * u3),
            b * math.cos(2 * math.pi * u3),
        ]
    )
    return q / np.linalg.norm(q)


def _axis_angle(axis: np.ndarray, theta: float) -> np.ndarray:
    return np.concatenate([axis * math.sin(theta / 2.0), [math.cos(theta / 2.0)]])


@st.composite
def near_identity_quaternions(draw) -> np.ndarray:
    """Rotations by 1e-9 .. 1e-3 rad (log-uniform) about a random axis."""
    theta = 10.0 ** draw(_log_small)
    return _axis_angle(draw(unit_vectors()), theta)


@st.composite
def near_half_turn_quaternions(draw) -> np.ndarray:
    """Rotations by π − 1e-9 .. π − 1e-3 rad about a random axis."""
    theta = math.pi - 10.0 ** draw(_log_small)
    return _axis_angle(draw(unit_vectors()), theta)


@st.composite
def half_turn_quaternions(draw) -> np.ndarray:
    """Rotations by exactly π: ``[k, 0]`` with ε4 == 0.0 exactly."""
    return np.concatenate([draw(unit_vectors()), [0.0]])


def rotations() -> st.SearchStrategy[np.ndarray]:
    """Unit quaternions (ε4 may have either sign) from the four families above."""
    base = st.one_of(
        uniform_quaternions(),
        near_identity_quaternions(),
        near_half_turn_quaternions(),
        half_turn_quaternions(),
    )
    return st.tuples(base, st.booleans()).map(lambda t: -t[0] if t[1] else t[0])


def angular_velocities(max_rad_s: float = 3.0) -> st.SearchStrategy[np.ndarray]:
    """Angular velocity 3-vectors with components in [−max_rad_s, max_rad_s]."""
    comp = st.floats(-max_rad_s, max_rad_s, allow_nan=False, allow_infinity=False)
    return st.tuples(comp, comp, comp).map(np.array)


def angles(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Finite floats in [lo, hi]."""
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def sign_equal(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """True when quaternions ``a`` and ``b`` agree to ``tol`` up to an overall sign."""
    return bool(np.max(np.abs(a - b)) <= tol or np.max(np.abs(a + b)) <= tol)
