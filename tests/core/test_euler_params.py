"""Property tests: teleop_core.euler_params against scipy's Rotation (eqs. 1-16, 39-45)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from scipy.spatial.transform import Rotation

from teleop_core import euler_params as ep
from tests.support.strategies import (
    PROPERTY,
    angles,
    angular_velocities,
    half_turn_quaternions,
    rotations,
    sign_equal,
    unit_vectors,
)

TOL = 1e-9


def _scipy_canonical(q: np.ndarray) -> np.ndarray:
    return -q if q[3] < 0.0 else q


def _advance(eps: np.ndarray, omega_base: np.ndarray, t: float) -> np.ndarray:
    """Orientation after rotating for time ``t`` at constant ``omega_base`` (base frame)."""
    step = Rotation.from_rotvec(omega_base * t).as_quat()
    return ep.multiply(step, eps)  # base-frame increment multiplies on the left


# ---------------------------------------------------------------- scipy agreement


@PROPERTY
@given(rotations())
def test_to_matrix_matches_scipy(q):
    np.testing.assert_allclose(ep.to_matrix(q), Rotation.from_quat(q).as_matrix(), atol=TOL)


@PROPERTY
@given(rotations())
def test_from_matrix_matches_scipy_and_is_canonical(q):
    R = Rotation.from_quat(q).as_matrix()
    ours = ep.from_matrix(R)
    ref = _scipy_canonical(Rotation.from_matrix(R).as_quat())
    assert ours[3] >= 0.0
    assert abs(np.linalg.norm(ours) - 1.0) < 1e-12
    if ours[3] == 0.0:  # half turn: q and −q are both canonical
        assert sign_equal(ours, ref, TOL)
    else:
        np.testing.assert_allclose(ours, ref, atol=TOL)
    np.testing.assert_allclose(ep.to_matrix(ours), R, atol=TOL)


@PROPERTY
@given(half_turn_quaternions())
def test_from_matrix_exact_half_turn_has_zero_scalar(q):
    out = ep.from_matrix(Rotation.from_quat(q).as_matrix())
    assert out[3] == 0.0
    assert sign_equal(out, q, TOL)


@PROPERTY
@given(rotations(), rotations())
def test_multiply_matches_scipy(a, b):
    ref = (Rotation.from_quat(a) * Rotation.from_quat(b)).as_quat()
    np.testing.assert_allclose(ep.multiply(a, b), ref, atol=TOL)  # same sign, not just same R
    np.testing.assert_allclose(
        ep.to_matrix(ep.multiply(a, b)), ep.to_matrix(a) @ ep.to_matrix(b), atol=TOL
    )


@PROPERTY
@given(rotations())
def test_inverse_matches_scipy(q):
    np.testing.assert_allclose(ep.inverse(q), Rotation.from_quat(q).inv().as_quat(), atol=TOL)
    np.testing.assert_allclose(ep.to_matrix(ep.inverse(q)), ep.to_matrix(q).T, atol=TOL)


@PROPERTY
@given(rotations(), rotations())
def test_relative_is_quaternion_of_RmT_Rs(m, s):
    rel = ep.relative(m, s)
    R_m_s = ep.to_matrix(m).T @ ep.to_matrix(s)  # eq. (14)
    ref = Rotation.from_matrix(R_m_s).as_quat()
    assert sign_equal(rel, ref, TOL)
    np.testing.assert_allclose(ep.to_matrix(rel), R_m_s, atol=TOL)
    # eqs. (15)-(16) are the Hamilton product conj(m) s, sign included
    exact = (Rotation.from_quat(m).inv() * Rotation.from_quat(s)).as_quat()
    np.testing.assert_allclose(rel, exact, atol=TOL)


@PROPERTY
@given(rotations(), rotations())
def test_relative_sign_flip_only_flips_sign(m, s):
    np.testing.assert_allclose(ep.relative(-m, s), -ep.relative(m, s), atol=TOL)
    np.testing.assert_allclose(ep.relative(m, -s), -ep.relative(m, s), atol=TOL)
    # and the orientation it describes does not change
    np.testing.assert_allclose(
        ep.to_matrix(ep.relative(-m, s)), ep.to_matrix(ep.relative(m, s)), atol=TOL
    )


@PROPERTY
@given(rotations())
def test_relative_to_itself_is_identity(q):
    np.testing.assert_allclose(ep.relative(q, q), ep.IDENTITY, atol=TOL)


@PROPERTY
@given(unit_vectors(), angles(-2 * math.pi, 2 * math.pi), angles(0.1, 10.0))
def test_from_axis_angle_matches_scipy(axis, theta, scale):
    ref = Rotation.from_rotvec(axis * theta).as_quat()
    np.testing.assert_allclose(ep.from_axis_angle(axis * scale, theta), ref, atol=TOL)


@PROPERTY
@given(rotations())
def test_angle_matches_scipy(q):
    a = ep.angle(q)
    assert 0.0 <= a <= math.pi
    assert abs(a - Rotation.from_quat(q).magnitude()) <= TOL
    assert ep.angle(-q) == a


@PROPERTY
@given(rotations())
def test_canonical(q):
    c = ep.canonical(q)
    assert c[3] >= 0.0
    assert sign_equal(c, q, 1e-15)


def test_skew_is_cross_product():
    a, b = np.array([0.3, -1.2, 2.0]), np.array([-0.7, 0.4, 1.1])
    np.testing.assert_allclose(ep.skew(a) @ b, np.cross(a, b), atol=1e-15)
    np.testing.assert_allclose(ep.skew(a).T, -ep.skew(a))


# ---------------------------------------------------------------- rates (eqs. 12-13, 43-44)

H = 1e-4  # central-difference step: truncation ~ H² |ω|³ ≈ 3e-7 worst case, round-off ~1e-12


@PROPERTY
@given(rotations(), rotations(), angular_velocities(), angular_velocities())
def test_w_matrix_is_derivative_of_relative(m, s, w_m, w_s):
    def rel(t):
        return ep.relative(_advance(m, w_m, t), _advance(s, w_s, t))[:3]

    fd = (rel(H) - rel(-H)) / (2 * H)
    np.testing.assert_allclose(ep.w_matrix(m, s) @ (w_s - w_m), fd, atol=1e-6)


@PROPERTY
@given(rotations(), angular_velocities())
def test_rates_are_derivative_of_parameters(q, w):
    fd = (_advance(q, w, H) - _advance(q, w, -H)) / (2 * H)
    np.testing.assert_allclose(ep.rates(q, w), fd, atol=1e-6)


@PROPERTY
@given(rotations(), angular_velocities())
def test_rates_keep_unit_norm(q, w):
    assert abs(q @ ep.rates(q, w)) < 1e-12  # d(|ε|²)/dt = 2 εᵀ ε̇ = 0


# ---------------------------------------------------------------- bad input

Q = np.array([0.1, -0.2, 0.3, 0.9])
Q = Q / np.linalg.norm(Q)
BAD_VALUES = [
    pytest.param(np.array([np.nan, 0.0, 0.0, 1.0]), id="nan"),
    pytest.param(np.array([0.0, np.inf, 0.0, 1.0]), id="inf"),
    pytest.param(np.zeros(3), id="short"),
    pytest.param(np.zeros((4, 1)), id="column"),
    pytest.param(np.array([0.0, 0.0, 0.0, 1.002]), id="norm+2e-3"),
    pytest.param(np.array([0.0, 0.0, 0.0, 0.998]), id="norm-2e-3"),
    pytest.param("abcd", id="string"),
]
QUAT_FUNCS = [
    ("eps", ep.to_matrix, lambda bad: (bad,)),
    ("eps", ep.canonical, lambda bad: (bad,)),
    ("eps", ep.inverse, lambda bad: (bad,)),
    ("eps", ep.angle, lambda bad: (bad,)),
    ("eps", ep.rates, lambda bad: (bad, np.zeros(3))),
    ("eps_a", ep.multiply, lambda bad: (bad, Q)),
    ("eps_b", ep.multiply, lambda bad: (Q, bad)),
    ("eps_m", ep.relative, lambda bad: (bad, Q)),
    ("eps_s", ep.relative, lambda bad: (Q, bad)),
    ("eps_m", ep.w_matrix, lambda bad: (bad, Q)),
    ("eps_s", ep.w_matrix, lambda bad: (Q, bad)),
]


@pytest.mark.parametrize("bad", BAD_VALUES)
@pytest.mark.parametrize(
    ("name", "func", "args"), QUAT_FUNCS, ids=[f"{f.__name__}-{n}" for n, f, _ in QUAT_FUNCS]
)
def test_bad_quaternion_raises_naming_argument(name, func, args, bad):
    with pytest.raises(ValueError, match=rf"^{name}:"):
        func(*args(bad))


@pytest.mark.parametrize(
    ("name", "call"),
    [
        ("omega_base", lambda: ep.rates(Q, [0.0, np.nan, 0.0])),
        ("omega_base", lambda: ep.rates(Q, [0.0, 0.0])),
        ("axis", lambda: ep.from_axis_angle([0.0, 0.0], 0.1)),
        ("axis", lambda: ep.from_axis_angle([0.0, np.inf, 0.0], 0.1)),
        ("axis", lambda: ep.from_axis_angle([0.0, 0.0, 0.0], 0.1)),
        ("theta_rad", lambda: ep.from_axis_angle([0.0, 0.0, 1.0], np.nan)),
        ("theta_rad", lambda: ep.from_axis_angle([0.0, 0.0, 1.0], np.inf)),
        ("theta_rad", lambda: ep.from_axis_angle([0.0, 0.0, 1.0], [0.1, 0.2])),
        ("R", lambda: ep.from_matrix(np.eye(4))),
        ("R", lambda: ep.from_matrix(np.full((3, 3), np.nan))),
        ("R", lambda: ep.from_matrix(2.0 * np.eye(3))),
        ("R", lambda: ep.from_matrix(np.diag([1.0, 1.0, -1.0]))),  # a reflection
        ("v", lambda: ep.skew([1.0, 2.0])),
        ("v", lambda: ep.skew([1.0, np.nan, 2.0])),
        ("eps", lambda: ep.normalize([0.0, 0.0, 0.0, 0.0])),
        ("eps", lambda: ep.normalize([0.0, 0.0, np.nan, 1.0])),
    ],
)
def test_other_bad_input_raises_naming_argument(name, call):
    with pytest.raises(ValueError, match=rf"^{name}:"):
        call()


def test_slightly_non_unit_quaternions_are_normalised():
    q = Q * (1.0 + 5e-4)
    np.testing.assert_allclose(ep.to_matrix(q), ep.to_matrix(Q), atol=1e-12)
    np.testing.assert_allclose(ep.inverse(q), ep.inverse(Q), atol=1e-12)
    assert abs(np.linalg.norm(ep.multiply(q, q)) - 1.0) < 1e-12
    assert abs(np.linalg.norm(ep.relative(q, Q)) - 1.0) < 1e-12
    np.testing.assert_allclose(ep.normalize(3.0 * Q), Q, atol=1e-15)


def test_from_matrix_accepts_single_precision_rotations():
    R = Rotation.from_rotvec([0.3, -0.2, 1.0]).as_matrix()
    out = ep.from_matrix(R.astype(np.float32))
    np.testing.assert_allclose(out, Rotation.from_matrix(R).as_quat(), atol=1e-6)
