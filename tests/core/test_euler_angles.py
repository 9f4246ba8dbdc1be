"""Euler angles (Z-Y-Z and roll-pitch-yaw) against scipy, their rate matrices, and Fig. 1."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from teleop_core import euler_angles as ea
from teleop_core import euler_params as ep
from tests.support.strategies import PROPERTY, angles, angular_velocities, rotations

TOL = 1e-9
PI = math.pi
SETS = {
    # name: (to_matrix, from_matrix, E, E_inv, condition, scipy sequence, beta range)
    "zyz": (
        ea.zyz_to_matrix,
        ea.zyz_from_matrix,
        ea.zyz_rate_matrix,
        ea.zyz_inverse_rate_matrix,
        ea.zyz_condition,
        "ZYZ",
        (0.0, PI),
    ),
    "rpy": (
        ea.rpy_to_matrix,
        ea.rpy_from_matrix,
        ea.rpy_rate_matrix,
        ea.rpy_inverse_rate_matrix,
        ea.rpy_condition,
        "xyz",
        (-PI / 2, PI / 2),
    ),
}
set_names = st.sampled_from(sorted(SETS))
_log_small = st.floats(-9.0, -3.0).map(lambda x: 10.0**x)


def _wrapped(a):
    return np.remainder(np.asarray(a) + PI, 2 * PI) - PI


@st.composite
def regular_angles(draw, name, margin=1e-3):
    """Angles in the canonical ranges, beta at least ``margin`` from the singularities."""
    lo, hi = SETS[name][6]
    return np.array(
        [draw(angles(-PI, PI)), draw(angles(lo + margin, hi - margin)), draw(angles(-PI, PI))]
    )


@st.composite
def near_singular_angles(draw, name):
    """beta within 1e-9..1e-3 of a singularity, or exactly on it."""
    lo, hi = SETS[name][6]
    off = draw(st.one_of(st.just(0.0), _log_small))
    beta = draw(st.sampled_from([lo + off, hi - off]))
    return np.array([draw(angles(-PI, PI)), beta, draw(angles(-PI, PI))])


# ---------------------------------------------------------------- matrices


@PROPERTY
@given(set_names, st.data())
def test_to_matrix_matches_scipy(name, data):
    to_m, seq = SETS[name][0], SETS[name][5]
    a = np.array([data.draw(angles(-2 * PI, 2 * PI)) for _ in range(3)])
    np.testing.assert_allclose(to_m(a), Rotation.from_euler(seq, a).as_matrix(), atol=TOL)


@PROPERTY
@given(set_names, st.data())
def test_from_matrix_matches_scipy_away_from_singularity(name, data):
    to_m, from_m, seq = SETS[name][0], SETS[name][1], SETS[name][5]
    a = data.draw(regular_angles(name))
    R = to_m(a)
    out = from_m(R)
    np.testing.assert_allclose(_wrapped(out - a), 0.0, atol=TOL)
    ref = Rotation.from_matrix(R).as_euler(seq)
    np.testing.assert_allclose(_wrapped(out - ref), 0.0, atol=TOL)


@PROPERTY
@given(set_names, rotations())
def test_from_matrix_round_trip_everywhere(name, q):
    to_m, from_m, _, _, _, _, (lo, hi) = SETS[name]
    R = ep.to_matrix(q)
    out = from_m(R)
    assert lo <= out[1] <= hi
    assert np.all(np.abs(out[[0, 2]]) <= PI)
    np.testing.assert_allclose(to_m(out), R, atol=TOL)


@PROPERTY
@given(set_names, st.data())
def test_from_matrix_round_trip_near_singularity(name, data):
    to_m, from_m = SETS[name][0], SETS[name][1]
    R = to_m(data.draw(near_singular_angles(name)))
    np.testing.assert_allclose(to_m(from_m(R)), R, atol=TOL)


@PROPERTY
@given(set_names, st.data(), rotations())
def test_round_trip_near_singularity_with_absolute_round_off(name, data, q):
    """M (Mᵀ R) carries ~1e-16 absolute noise in every entry: alpha and gamma are then
    individually ill-conditioned near the singularity, but the returned triple must still
    reproduce R (a naive atan2(r32, −r31) for gamma misses by ~1e-7 here)."""
    to_m, from_m = SETS[name][0], SETS[name][1]
    M = ep.to_matrix(q)
    R = M @ (M.T @ to_m(data.draw(near_singular_angles(name))))
    np.testing.assert_allclose(to_m(from_m(R)), R, atol=TOL)


def test_singular_convention_puts_rotation_in_alpha():
    np.testing.assert_allclose(ea.zyz_from_matrix(ea.zyz_to_matrix([0.3, 0.0, 0.4])), [0.7, 0, 0])
    np.testing.assert_allclose(ea.zyz_from_matrix(ea.zyz_to_matrix([0.3, PI, 0.4])), [-0.1, PI, 0])
    out = ea.rpy_from_matrix(ea.rpy_to_matrix([0.3, PI / 2, 0.4]))
    np.testing.assert_allclose(out, [-0.1, PI / 2, 0.0], atol=1e-7)


# ---------------------------------------------------------------- rate matrices

H = 1e-5


@PROPERTY
@given(set_names, st.data(), angular_velocities())
def test_rate_matrix_by_finite_differences(name, data, rates):
    to_m, E = SETS[name][0], SETS[name][2]
    a = np.array([data.draw(angles(-PI, PI)) for _ in range(3)])
    R = to_m(a)
    dR = (to_m(a + H * rates) - to_m(a - H * rates)) / (2 * H)
    W = dR @ R.T  # [ω]× with ω in the base frame
    omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
    np.testing.assert_allclose(E(a) @ rates, omega, atol=1e-6)
    assert math.isclose(
        np.linalg.det(E(a)), -math.sin(a[1]) if name == "zyz" else math.cos(a[1]), abs_tol=1e-12
    )


@PROPERTY
@given(set_names, st.data())
def test_inverse_rate_matrix_inverts(name, data):
    E, E_inv, cond = SETS[name][2], SETS[name][3], SETS[name][4]
    a = data.draw(regular_angles(name, margin=1e-2))
    np.testing.assert_allclose(E_inv(a) @ E(a), np.eye(3), atol=1e-9)
    assert math.isclose(cond(a), np.linalg.cond(E(a)), rel_tol=1e-6)


@PROPERTY
@given(set_names, st.data(), angular_velocities())
def test_inverse_rate_matrix_is_derivative_of_from_matrix(name, data, omega):
    to_m, from_m, E_inv = SETS[name][0], SETS[name][1], SETS[name][3]
    a = data.draw(regular_angles(name, margin=0.2))
    R = to_m(a)

    def angles_at(t):
        return from_m(Rotation.from_rotvec(omega * t).as_matrix() @ R)  # ω in the base frame

    fd = _wrapped(angles_at(H) - angles_at(-H)) / (2 * H)
    np.testing.assert_allclose(E_inv(a) @ omega, fd, atol=1e-6)


@pytest.mark.parametrize(
    ("name", "a"), [("zyz", [0.3, 0.0, 0.2]), ("zyz", [-1.0, PI, 0.0]), ("rpy", [0.0, PI / 2, 0.5])]
)
def test_singularity_is_reported_honestly(name, a):
    E_inv, cond = SETS[name][3], SETS[name][4]
    inv = E_inv(a)
    assert np.all(np.isfinite(inv)) and not np.any(np.isnan(inv))
    assert np.max(np.abs(inv)) > 1e15
    assert cond(a) > 1e15


def test_exact_singularity_condition_is_inf():
    assert ea.zyz_condition([0.0, 0.0, 0.0]) == math.inf
    assert ea.zyz_condition([0.0, 0.0, 1.0]) == math.inf
    inv = ea.zyz_inverse_rate_matrix([0.0, 0.0, 0.0])
    assert inv[2, 0] > 1e300 and inv[2, 1] == 0.0  # cos(0)/tiny and 0/tiny: huge, not NaN


# ---------------------------------------------------------------- Fig. 1


def test_fig1_small_x_rotation_needs_90_degree_jumps():
    """Rx(theta) from the identity: alpha, gamma jump to −90°, +90° however small theta."""
    np.testing.assert_allclose(ea.zyz_from_matrix(np.eye(3)), [0.0, 0.0, 0.0], atol=0)
    for theta in [1e-8, 1e-5, 1e-2, 0.5]:
        out = ea.zyz_from_matrix(ep.to_matrix(ep.from_axis_angle([1, 0, 0], theta)))
        np.testing.assert_allclose(out, [-PI / 2, theta, PI / 2], atol=1e-12)


def test_fig1_angle_rates_unbounded_euler_parameter_rates_bounded():
    """Along R(t) = Rx(w t) through t = 0, finite differences of the Z-Y-Z angles grow like
    1/h (the 90° jump), while the Euler parameters' differences converge to eqs. (12)-(13)."""
    w = 0.2
    omega = np.array([w, 0.0, 0.0])

    def path(t):
        return ep.to_matrix(ep.from_axis_angle([1, 0, 0], w * t))

    prev = 0.0
    for h in [1e-2, 1e-4, 1e-6]:
        fd_angles = (ea.zyz_from_matrix(path(h)) - ea.zyz_from_matrix(path(0.0))) / h
        assert abs(fd_angles[0]) > 0.9 * (PI / 2) / h > prev  # alpha rate ~ (π/2)/h → ∞
        prev = abs(fd_angles[0])
        fd_eps = (ep.from_matrix(path(h)) - ep.from_matrix(path(-h))) / (2 * h)
        np.testing.assert_allclose(fd_eps, ep.rates(ep.IDENTITY, omega), atol=1e-6)
    for t in np.linspace(-10.0, 10.0, 41):  # Euler-parameter rates: bounded by |ω|/2 everywhere
        assert np.linalg.norm(ep.rates(ep.from_matrix(path(t)), omega)) <= 0.5 * w + 1e-15


@pytest.mark.parametrize("alpha", [0.0, 0.4, -1.0])
def test_fig1_inverse_rate_grows_like_cosec_beta(alpha):
    """Commanding ω about x near beta = 0 needs angle rates ∝ 1/sin(beta) (Fu, p. 235)."""
    w = 0.2
    omega = np.array([w, 0.0, 0.0])
    for beta in 10.0 ** -np.arange(1, 10):
        rates = ea.zyz_inverse_rate_matrix([alpha, beta, 0.0]) @ omega
        # gamma_dot · sin(beta) stays w cos(alpha): the rate itself grows without bound
        assert math.isclose(rates[2] * math.sin(beta), w * math.cos(alpha), rel_tol=1e-12)
        assert math.isclose(rates[0] * math.tan(beta), -w * math.cos(alpha), rel_tol=1e-12)
        assert math.isclose(
            ea.zyz_condition([alpha, beta, 0.0]) * math.sin(beta),
            1.0 + math.cos(beta),
            rel_tol=1e-12,
        )
        q = ep.from_matrix(ea.zyz_to_matrix([alpha, beta, 0.0]))
        assert np.linalg.norm(ep.rates(q, omega)) <= 0.5 * w + 1e-15


def test_rpy_singular_at_pitch_90_degrees():
    for off in 10.0 ** -np.arange(1, 9):
        beta = PI / 2 - off
        rates = ea.rpy_inverse_rate_matrix([0.0, beta, 0.0]) @ np.array([1.0, 0.0, 0.0])
        assert math.isclose(rates[0] * math.cos(beta), 1.0, rel_tol=1e-12)  # sec(beta)
    assert ea.rpy_condition([0.0, 0.0, 0.0]) == 1.0
    assert ea.zyz_condition([0.0, PI / 2, 0.0]) == pytest.approx(1.0)


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "func",
    [
        ea.zyz_to_matrix,
        ea.zyz_rate_matrix,
        ea.zyz_inverse_rate_matrix,
        ea.zyz_condition,
        ea.rpy_to_matrix,
        ea.rpy_rate_matrix,
        ea.rpy_inverse_rate_matrix,
        ea.rpy_condition,
    ],
)
@pytest.mark.parametrize("bad", [[0.0, 1.0], [0.0, np.nan, 0.0], [np.inf, 0, 0], [[0, 0, 0]]])
def test_bad_angles_raise(func, bad):
    with pytest.raises(ValueError, match=r"^angles:"):
        func(bad)


@pytest.mark.parametrize("func", [ea.zyz_from_matrix, ea.rpy_from_matrix])
@pytest.mark.parametrize("bad", [np.eye(2), 1.1 * np.eye(3), -np.eye(3), np.full((3, 3), np.nan)])
def test_bad_matrix_raises(func, bad):
    with pytest.raises(ValueError, match=r"^R:"):
        func(bad)
