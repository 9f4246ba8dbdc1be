"""Liapunov function (eqs. 46-63), mean eigenvalue (eqs. 34-35), limit cycles (eqs. 64-65)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from teleop_core import stability as stab
from teleop_core.friction import PreloadFunction
from tests.support.strategies import PROPERTY


def _spd(rng, n):
    a = rng.normal(size=(n, n))
    return a @ a.T + n * np.eye(n)


# ---------------------------------------------------------------- Liapunov function


class LinearTeleoperator:
    """Master (6 joints) and slave (7 joints) with constant inertia and linear kinematics
    ``x = J q`` (so C = 0 and eq. 54 holds trivially), under the controllers of eq. (36) with
    the redundancy torque of eq. (28), the hand model of eq. (48) and the environment of
    case 2. L is quadratic in the state, so a central difference of L along the vector field
    is exact up to round-off."""

    def __init__(self, seed, gain_ratio=1.0):
        rng = np.random.default_rng(seed)
        self.M_m, self.M_s = _spd(rng, 6), _spd(rng, 7)
        self.J_m, self.J_s, self.J_elb = (rng.normal(size=s) for s in [(6, 6), (6, 7), (3, 7)])
        self.alpha = rng.uniform(0.2, 3.0)
        self.K_ps, self.K_vs = rng.uniform(1, 10, 6), rng.uniform(0.5, 2, 6)
        self.K_pm = gain_ratio * self.alpha * self.K_ps  # eq. (55): K_pm = α K_ps
        self.K_vm = self.alpha * self.K_vs
        self.K_phand, self.K_vhand = rng.uniform(1, 5, 6), rng.uniform(0.1, 1, 6)
        self.K_pselb, self.k_damp = rng.uniform(1, 5, 3), rng.uniform(0.1, 1)
        self.K_psext, self.K_vsext = rng.uniform(5, 50, 6), rng.uniform(0.1, 1, 6)
        self.x_des, self.x_E = rng.normal(size=6), rng.normal(size=6)
        self.x_elb_des = rng.normal(size=3)

    def split(self, z):
        return z[:6], z[6:13], z[13:19], z[19:26]

    def f(self, z):
        q_m, q_s, qd_m, qd_s = self.split(z)
        e = self.J_s @ q_s - self.J_m @ q_m
        e_dot = self.J_s @ qd_s - self.J_m @ qd_m
        tau_m = self.J_m.T @ (self.K_pm * e + self.K_vm * e_dot)
        F_hand = self.K_phand * (self.J_m @ q_m - self.x_des) + self.K_vhand * (self.J_m @ qd_m)
        tau_red = self.J_elb.T @ (self.K_pselb * (self.x_elb_des - self.J_elb @ q_s))
        tau_s = -self.J_s.T @ (self.K_ps * e + self.K_vs * e_dot) + tau_red - self.k_damp * qd_s
        F_ext = self.K_psext * (self.J_s @ q_s - self.x_E) + self.K_vsext * (self.J_s @ qd_s)
        qdd_m = np.linalg.solve(self.M_m, tau_m - self.J_m.T @ F_hand)
        qdd_s = np.linalg.solve(self.M_s, tau_s - self.J_s.T @ F_ext)
        return np.concatenate([qd_m, qd_s, qdd_m, qdd_s])

    def terms(self, z):
        q_m, q_s, qd_m, qd_s = self.split(z)
        return stab.lyapunov(
            qd_m,
            self.M_m,
            qd_s,
            self.M_s,
            self.J_s @ q_s - self.J_m @ q_m,
            self.K_pm,
            self.alpha,
            e_hand=self.x_des - self.J_m @ q_m,
            K_p2=self.K_phand,
            e_elb=self.x_elb_des - self.J_elb @ q_s,
            K_pselb=self.K_pselb,
            e_env=self.J_s @ q_s - self.x_E,
            K_psext=self.K_psext,
        )

    def predicted_rate(self, z):
        _, _, qd_m, qd_s = self.split(z)
        return stab.lyapunov_rate(
            self.J_s @ qd_s - self.J_m @ qd_m,
            self.K_vm,
            qd_s,
            self.k_damp,
            self.alpha,
            xd_m=self.J_m @ qd_m,
            K_vhand=self.K_vhand,
            xd_s=self.J_s @ qd_s,
            K_vsext=self.K_vsext,
        )

    def fd_rate(self, z, h=1e-6):
        fz = self.f(z)
        return (self.terms(z + h * fz).total - self.terms(z - h * fz).total) / (2 * h)


@PROPERTY
@given(st.integers(0, 2**31 - 1))
def test_lyapunov_derivative_is_eq63_dissipation(seed):
    sys = LinearTeleoperator(seed % 50)
    z = np.random.default_rng(seed).normal(size=26)
    predicted = sys.predicted_rate(z)
    assert predicted <= 0.0
    assert math.isclose(sys.fd_rate(z), predicted, rel_tol=1e-6, abs_tol=1e-6)
    assert sys.terms(z).total > 0.0


def test_lyapunov_derivative_breaks_without_gain_relation():
    """With K_pm ≠ α K_ps the coupling work no longer cancels (eq. 55) and dL/dt ≠ eq. (63)."""
    sys = LinearTeleoperator(3, gain_ratio=2.0)
    z = np.random.default_rng(0).normal(size=26)
    assert abs(sys.fd_rate(z) - sys.predicted_rate(z)) > 1e-2 * abs(sys.predicted_rate(z))


def test_lyapunov_breakdown_and_gain_forms():
    t = stab.lyapunov(
        [1.0, 2.0],
        np.diag([2.0, 1.0]),
        [1.0],
        [[4.0]],
        [0.1] * 6,
        [100.0] * 6,
        alpha=0.5,
        e_hand=[0.2, 0.0, 0.0],
        K_p2=[10.0, 1.0, 1.0],
        e_elb=[0.0, 1.0, 0.0],
        K_pselb=np.eye(3),
        e_env=[0.0, 0.0, 0.1],
        K_psext=[0.0, 0.0, 1000.0],
    )
    assert t.kinetic_master == pytest.approx(0.5 * (2.0 + 4.0))
    assert t.kinetic_slave == pytest.approx(0.5 * 0.5 * 4.0)
    assert t.coupling == pytest.approx(0.5 * 100.0 * 0.06)
    assert t.hand == pytest.approx(0.5 * 10.0 * 0.04)
    assert t.elbow == pytest.approx(0.5 * 0.5 * 1.0)
    assert t.environment == pytest.approx(0.5 * 0.5 * 1000.0 * 0.01)
    assert t.total == pytest.approx(3.0 + 1.0 + 3.0 + 0.2 + 0.25 + 2.5)
    full = stab.lyapunov(
        [1.0, 2.0], np.diag([2.0, 1.0]), [1.0], [[4.0]], [0.1] * 6, np.diag([100.0] * 6), alpha=0.5
    )
    assert full.coupling == pytest.approx(t.coupling)
    assert full.hand == full.elbow == full.environment == 0.0


@pytest.mark.parametrize(
    ("name", "kwargs"),
    [
        ("K_p1", {"K_p1": [1.0] * 5}),
        ("K_p1", {"K_p1": np.eye(5)}),
        ("M_m", {"M_m": np.eye(3)}),
        ("qd_m", {"qd_m": [np.nan, 0.0]}),
        ("e", {"e": [[0.0] * 6]}),
        ("alpha", {"alpha": 0.0}),
        ("alpha", {"alpha": -1.0}),
        ("K_p2", {"e_hand": [0.0, 0.0, 0.0]}),
        ("e_elb", {"K_pselb": [1.0, 1.0, 1.0]}),
        ("K_psext", {"e_env": [0.0] * 3, "K_psext": [1.0] * 6}),
    ],
)
def test_lyapunov_bad_input(name, kwargs):
    args = {
        "qd_m": [0.0, 0.0],
        "M_m": np.eye(2),
        "qd_s": [0.0],
        "M_s": [[1.0]],
        "e": [0.0] * 6,
        "K_p1": [1.0] * 6,
    } | kwargs
    with pytest.raises(ValueError, match=rf"^{name}:"):
        stab.lyapunov(**args)


# ---------------------------------------------------------------- mean eigenvalue


@PROPERTY
@given(st.integers(0, 2**31 - 1), st.booleans())
def test_mean_eigenvalue_is_mean_of_eq34_eigenvalues(seed, full_gains):
    rng = np.random.default_rng(seed)
    n = 7
    M, J = _spd(rng, n), rng.normal(size=(6, n))
    K_vs = rng.uniform(0.1, 20.0, 6)
    K_ps = rng.normal(scale=100.0, size=(6, 6))  # any K_ps, even non-symmetric
    k_damp = rng.uniform(0.0, 5.0)
    if full_gains:
        K_vs = np.diag(K_vs) + 0.01 * rng.normal(size=(6, 6))
    Kv = K_vs if K_vs.ndim == 2 else np.diag(K_vs)
    Minv = np.linalg.inv(M)  # eq. (34) as a first-order system, built independently
    D = J.T @ Kv @ J + k_damp * np.eye(n)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ J.T @ K_ps @ J, -Minv @ D]])
    sigma = stab.mean_eigenvalue(M, J, K_vs, k_damp)
    assert math.isclose(sigma, np.mean(np.linalg.eigvals(A)).real, rel_tol=1e-8, abs_tol=1e-10)
    np.testing.assert_allclose(stab.linearised_slave(M, J, K_ps, K_vs, k_damp), A, atol=1e-9)
    if not full_gains:
        assert sigma < 0.0


def test_mean_eigenvalue_scalar_case():
    # one joint, J = 1: λ² + (k_v + k_d)/m λ + k_p/m = 0, mean of the roots = −(k_v + k_d)/(2m)
    assert stab.mean_eigenvalue([[2.0]], [[1.0]], [3.0], 1.0) == pytest.approx(-1.0)


@pytest.mark.parametrize(
    ("name", "args"),
    [
        ("J_s", (np.eye(2), [1.0, 1.0], [1.0], 0.0)),
        ("M_s", (np.eye(3), np.eye(2), [1.0, 1.0], 0.0)),
        ("K_vs", (np.eye(2), np.eye(2), [1.0], 0.0)),
        ("k_damp", (np.eye(2), np.eye(2), [1.0, 1.0], -1.0)),
        ("J_s", (np.eye(2), [[1.0, np.nan], [0.0, 1.0]], [1.0, 1.0], 0.0)),
    ],
)
def test_mean_eigenvalue_bad_input(name, args):
    with pytest.raises(ValueError, match=rf"^{name}:"):
        stab.mean_eigenvalue(*args)


# ---------------------------------------------------------------- describing functions

PHI = np.linspace(0.0, 2 * np.pi, 400_000, endpoint=False)


def _first_harmonic(f, A):
    """(in-phase, quadrature) gains of f(A sin φ) over the input amplitude A."""
    y = f(A * np.sin(PHI))
    return 2 * np.mean(y * np.sin(PHI)) / A, 2 * np.mean(y * np.cos(PHI)) / A


@pytest.mark.parametrize("A", [0.01, 0.3, 2.0, 50.0])
def test_describing_functions_match_first_harmonic(A):
    P, d, Fc = 0.4, 0.05, 0.7
    plf = PreloadFunction(preload_nm=(P,), threshold_nm=(d,))
    cases = [
        (lambda u: P * np.sign(u), stab.preload_describing_function(A, P)),
        (lambda u: plf(u[:, None])[:, 0] - u, stab.preload_describing_function(A, P, d)),
        (lambda u: plf(u[:, None])[:, 0], stab.plf_describing_function(A, P, d)),
        (lambda v: Fc * np.sign(v), stab.coulomb_describing_function(A, Fc)),
    ]
    for f, expected in cases:
        real, quad = _first_harmonic(f, A)
        assert expected > 0.0
        assert real == pytest.approx(expected, rel=1e-4)
        assert abs(quad) < 1e-4 * expected  # real: no phase shift
    assert stab.preload_describing_function(A, P) == pytest.approx(4 * P / (math.pi * A))


# ---------------------------------------------------------------- limit cycles

positive = st.floats(1e-3, 1e3)


@PROPERTY
@given(
    positive,
    positive,
    positive,
    positive,
    st.floats(0.0, 1e2),
    st.floats(0.0, 10.0),
    st.floats(0.0, 10.0),
    st.floats(0.0, 1.0),
)
def test_no_limit_cycle_with_positive_parameters(Kp, Kv, KT, J_L, K_vf, P, Fc, d):
    r = stab.limit_cycle_check(Kp, Kv, KT, J_L, K_vf, P, coulomb=Fc, threshold=d)
    assert not r.exists and r.stable is None and math.isnan(r.amplitude_rad)
    assert r.damping_margin >= K_vf + KT * Kv > 0.0
    assert r.residuals[0] == pytest.approx(r.damping_margin)


def _simulate_amplitude(A0, Kp, Kv, KT, J_L, K_vf, P, d, T=3.0, dt=1e-4):
    """Peak |θ| over the last 0.5 s of the single-joint loop of Fig. 5 (symplectic Euler)."""
    th, om, peak, n = A0, 0.0, 0.0, int(T / dt)
    for k in range(n):
        u = -Kp * th - Kv * om
        s = math.copysign(1.0, u) if abs(u) >= d else u / d
        om += dt * (KT * (u + P * s) - K_vf * om) / J_L
        th += dt * om
        if k >= n - int(0.5 / dt):
            peak = max(peak, abs(th))
    return peak


LOOP = {"Kp": 2.0, "Kv": 0.02, "KT": 1.0, "J_L": 0.01, "P": 0.05, "d": 1e-3}


def test_negative_damping_predicts_limit_cycle_confirmed_by_simulation():
    """K_vf = −0.05 (phase lag / backlash as negative damping): K_vf + KT K_v < 0, so large
    swings grow while the preload's damping (∝ 1/A) kills small ones: an unstable cycle."""
    p = LOOP
    ideal = stab.limit_cycle_check(p["Kp"], p["Kv"], p["KT"], p["J_L"], -0.05, p["P"])
    # hand solution (ideal relay): KT K_v N = 0.05 -> N = 2.5, ω² = K_p KT N / J_L = 500
    assert ideal.exists and ideal.stable is False
    assert ideal.frequency_rad_s == pytest.approx(math.sqrt(500.0), rel=1e-6)
    A_u = 4 * p["P"] / (math.pi * 1.5)
    A_hand = A_u / math.hypot(2.0, 0.02 * math.sqrt(500.0))
    assert ideal.amplitude_rad == pytest.approx(A_hand, rel=1e-6)
    r = stab.limit_cycle_check(p["Kp"], p["Kv"], p["KT"], p["J_L"], -0.05, p["P"], threshold=p["d"])
    assert r.exists and r.stable is False
    assert np.allclose(r.residuals, 0.0, atol=1e-9)
    assert r.amplitude_rad == pytest.approx(ideal.amplitude_rad, rel=1e-3)  # blend: tiny effect
    args = (p["Kp"], p["Kv"], p["KT"], p["J_L"], -0.05, p["P"], p["d"])
    assert _simulate_amplitude(0.8 * r.amplitude_rad, *args) < 1e-3 * r.amplitude_rad
    assert _simulate_amplitude(1.25 * r.amplitude_rad, *args) > 2.0 * r.amplitude_rad


def test_positive_damping_simulation_settles():
    p = LOOP
    r = stab.limit_cycle_check(p["Kp"], p["Kv"], p["KT"], p["J_L"], 0.01, p["P"], threshold=p["d"])
    assert not r.exists
    args = (p["Kp"], p["Kv"], p["KT"], p["J_L"], 0.01, p["P"], p["d"])
    assert _simulate_amplitude(0.3, *args) < 1e-4


def test_negative_damping_covered_by_controller_has_no_cycle():
    r = stab.limit_cycle_check(2.0, 0.02, 1.0, 0.01, -0.01, 0.05)  # K_vf + KT K_v = 0.01 > 0
    assert not r.exists
    assert r.damping_margin == pytest.approx(0.01, rel=1e-3)


@pytest.mark.parametrize(
    ("name", "args", "kwargs"),
    [
        ("Kp", (0.0, 1.0, 1.0, 1.0, 0.0, 0.1), {}),
        ("J_L", (1.0, 1.0, 1.0, -1.0, 0.0, 0.1), {}),
        ("K_vf", (1.0, 1.0, 1.0, 1.0, np.nan, 0.1), {}),
        ("preload", (1.0, 1.0, 1.0, 1.0, 0.0, -0.1), {}),
        ("coulomb", (1.0, 1.0, 1.0, 1.0, 0.0, 0.1), {"coulomb": np.inf}),
        ("amplitudes_rad", (1.0, 1.0, 1.0, 1.0, 0.0, 0.1), {"amplitudes_rad": [0.0, 1.0]}),
    ],
)
def test_limit_cycle_bad_input(name, args, kwargs):
    with pytest.raises(ValueError, match=rf"^{name}:"):
        stab.limit_cycle_check(*args, **kwargs)


def test_preload_describing_function_limits():
    P = 0.3
    assert stab.preload_describing_function(1.0, P, 1e-309) == pytest.approx(4 * P / math.pi)
    assert stab.preload_describing_function(0.01, P, 0.01) == pytest.approx(P / 0.01)  # A = δ
    assert stab.preload_describing_function(0.005, P, 0.01) == pytest.approx(P / 0.01)  # linear
    edge = stab.preload_describing_function(np.array([0.01, 0.01 * (1 + 1e-9)]), P, 0.01)
    assert edge[1] == pytest.approx(edge[0], rel=1e-4)  # continuous at A = δ
    assert stab.plf_describing_function(2.0, P) == pytest.approx(1 + 2 * P / math.pi)
