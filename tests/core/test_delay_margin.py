"""The linear delay-margin model of the lockstep loop (teleop_core.stability.delay)."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace

import numpy as np
import pytest

from services.tune.blas import single_blas_thread
from teleop_core.stability.delay import (
    AxisLoop,
    SideAxis,
    loop_polynomials,
    side_tick,
    spectral_radius,
    state_matrix,
)
from teleop_core.stability.delay_margin import delay_margin, loop_gain_peak, unstable_roots

# One axis of the default cell (services.tune.plant: x of the common frame, home poses).
MASTER = SideAxis(0.497, spring_n_per_m=133.3, damper_n_s_per_m=8.89)
SLAVE = SideAxis(8.18)
WALL = replace(SLAVE, contact_stiffness_n_per_m=3.0e4, contact_damping_n_s_per_m=300.0)


@pytest.fixture(autouse=True, scope="module")
def _one_blas_thread():
    """Small eigenvalue problems: OpenBLAS threads only contend on 2 shared cores."""
    with single_blas_thread():
        yield


def coupled(alpha=0.25, kp=2000.0, kv=40.0, slave=SLAVE, master=MASTER, **kw) -> AxisLoop:
    """K_pm = α K_ps, K_vm = α K_vs (eq. 55)."""
    return AxisLoop(master, slave, alpha * kp, alpha * kv, kp, kv,
                    slave_damping_n_s_per_m=10.0, **kw)


def simulate(loop: AxisLoop, d_m2s: int, d_s2m: int, ticks: int, x_m0: float = 1e-3):
    """The lockstep loop written out tick by tick, independently of the state matrix: each
    tick both controllers read the states, use the peer's sample of ``d`` ticks ago (zero
    before tick 0) and hold their force; each arm then takes its physics steps
    ``m (v⁺ − v) = h (u − k x − b v − k_e x⁺ − b_e v⁺)``, ``x⁺ = x + h v⁺``, and the wrist
    sensor samples ``−k_e x − b_e v`` through its low-pass (sim_hw.ft_sensor). Returns x_s."""
    fc = loop.sensor_lowpass_hz
    a = 1.0 if fc is None else 1.0 - math.exp(-2.0 * math.pi * fc * loop.period_s)
    state = {"m": [x_m0, 0.0], "s": [0.0, 0.0]}
    sensed = 0.0
    sent = {"m": deque([(0.0, 0.0)] * d_m2s), "s": deque([(0.0, 0.0, 0.0)] * d_s2m)}
    out = np.empty(ticks)
    for k in range(ticks):
        sent["m"].append(tuple(state["m"]))
        sent["s"].append((*state["s"], sensed))
        (xm_d, vm_d), (xs_d, vs_d, f_d) = sent["m"].popleft(), sent["s"].popleft()
        (xm, vm), (xs, vs) = state["m"], state["s"]
        u = {"m": loop.kp_master_n_per_m * (xs_d - xm) + loop.kv_master_n_s_per_m * (vs_d - vm)
             + loop.force_feedback_gain * f_d,
             "s": loop.kp_slave_n_per_m * (xm_d - xs) + loop.kv_slave_n_s_per_m * (vm_d - vs)
             - loop.slave_damping_n_s_per_m * vs}
        out[k] = xs
        for key, side in (("m", loop.master), ("s", loop.slave)):
            x, v = state[key]
            h = loop.period_s / side.substeps
            for _ in range(side.substeps):
                lhs = side.mass_kg + h * side.contact_damping_n_s_per_m \
                    + h * h * side.contact_stiffness_n_per_m
                rhs = side.mass_kg * v + h * (u[key] - side.spring_n_per_m * x
                                              - side.damper_n_s_per_m * v
                                              - side.contact_stiffness_n_per_m * x)
                v = rhs / lhs
                x = x + h * v
            state[key] = [x, v]
        raw = -(loop.slave.contact_stiffness_n_per_m * state["s"][0]
                + loop.slave.contact_damping_n_s_per_m * state["s"][1])
        sensed += a * (raw - sensed)
    return out


def growth_per_tick(x: np.ndarray, window: int = 600) -> float:
    """Envelope growth per tick between a middle window and the last one."""
    n = x.size
    a1 = np.abs(x[n // 2 - window: n // 2]).max()
    a2 = np.abs(x[n - window:]).max()
    return math.exp(math.log(a2 / a1) / (n / 2))


@pytest.fixture(scope="module")
def free_margin():
    return delay_margin(coupled(), 400.0, ())


def test_simulation_matches_spectral_radius_on_both_sides_of_the_margin(free_margin):
    loop = coupled()
    d0 = free_margin.rtt_ticks
    assert d0 is not None
    for d in (d0 - 40, d0 + 40):
        rho = spectral_radius(loop, d)
        g = growth_per_tick(simulate(loop, d - d // 2, d // 2, 12000))
        assert (rho > 1.0) == (d > d0) == (g > 1.0)
        assert abs(math.log(g) - math.log(rho)) < 0.1 * abs(math.log(rho))


@pytest.mark.parametrize(("k_f", "lowpass_hz"), [(0.0, None), (0.3, None), (0.3, 20.0)])
def test_simulation_with_substeps_wall_and_sensor_matches_the_state_matrix(k_f, lowpass_hz):
    soft = replace(SLAVE, contact_stiffness_n_per_m=1500.0, contact_damping_n_s_per_m=15.0,
                   substeps=2)
    loop = coupled(slave=soft, master=replace(MASTER, substeps=3), force_feedback_gain=k_f,
                   sensor_lowpass_hz=lowpass_hz)
    A = state_matrix(loop, 7, 4)
    z = np.zeros(A.shape[0])
    z[0] = 1e-3
    xs = []
    for _ in range(300):
        xs.append(z[2])
        z = A @ z
    np.testing.assert_allclose(xs, simulate(loop, 7, 4, 300), rtol=1e-9, atol=1e-15)


def test_characteristic_polynomial_roots_are_the_eigenvalues():
    loop = coupled(slave=WALL, force_feedback_gain=0.1, sensor_lowpass_hz=50.0)
    a, n = loop_polynomials(loop)
    assert a.size == 6 and n.size <= a.size - 1  # sides of 2 and 3 states
    for d in (0, 9, 40):
        p = np.concatenate([a, np.zeros(d)])
        p[-n.size:] -= n
        roots = np.roots(p)
        eig = np.linalg.eigvals(state_matrix(loop, d, 0))
        assert np.abs(roots).max() == pytest.approx(np.abs(eig).max(), rel=1e-8)


def test_the_margin_is_where_the_spectral_radius_crosses_one(free_margin):
    loop = coupled()
    d0 = free_margin.rtt_ticks
    assert spectral_radius(loop, d0 - 1) <= 1.0 < spectral_radius(loop, d0)
    assert free_margin.rtt_ms == pytest.approx(d0 * 1.0)
    assert free_margin.radius_at_margin == pytest.approx(spectral_radius(loop, d0))
    assert 0.5 < free_margin.frequency_hz < 20.0
    assert all(spectral_radius(loop, d) < 1.0 for d in range(0, d0, 17))


def test_only_the_round_trip_matters():
    loop = coupled()
    rhos = [np.abs(np.linalg.eigvals(state_matrix(loop, a, 60 - a))).max() for a in (0, 13, 60)]
    np.testing.assert_allclose(rhos, rhos[0], rtol=1e-9)


def test_unstable_roots_agrees_with_the_eigenvalues(free_margin):
    loop = coupled()
    for d in (0, 1, 50, free_margin.rtt_ticks - 1, free_margin.rtt_ticks, 260):
        eig = np.linalg.eigvals(state_matrix(loop, d - d // 2, d // 2))
        assert unstable_roots(loop, d) == int(np.sum(np.abs(eig) > 1.0))


@pytest.mark.parametrize("seed", range(6))
def test_zero_delay_is_stable_for_positive_gains(seed):
    rng = np.random.default_rng(seed)
    master = SideAxis(rng.uniform(0.1, 2.0), rng.uniform(0.0, 500.0), rng.uniform(0.0, 20.0))
    slave = SideAxis(rng.uniform(1.0, 10.0), 0.0, rng.uniform(0.0, 5.0),
                     rng.uniform(0.0, 3e4), rng.uniform(0.0, 300.0))
    loop = coupled(rng.uniform(0.1, 2.0), rng.uniform(100, 3000), rng.uniform(1, 60),
                   slave=slave, master=master)
    assert spectral_radius(loop, 0) < 1.0


@pytest.mark.parametrize("integrator", ["semi_implicit", "zoh"])
def test_zero_delay_matches_the_continuous_system(integrator):
    dt = 1e-4
    loop = coupled(slave=replace(WALL, contact_stiffness_n_per_m=5000.0), period_s=dt,
                   integrator=integrator)
    m, s = loop.master, loop.slave
    k_m = m.spring_n_per_m + loop.kp_master_n_per_m
    b_m = m.damper_n_s_per_m + loop.kv_master_n_s_per_m
    k_s = s.contact_stiffness_n_per_m + loop.kp_slave_n_per_m
    b_s = s.contact_damping_n_s_per_m + loop.kv_slave_n_s_per_m + loop.slave_damping_n_s_per_m
    Ac = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-k_m, -b_m, loop.kp_master_n_per_m, loop.kv_master_n_s_per_m],
        [0.0, 0.0, 0.0, 1.0],
        [loop.kp_slave_n_per_m, loop.kv_slave_n_s_per_m, -k_s, -b_s],
    ])
    Ac[1] /= m.mass_kg
    Ac[3] /= s.mass_kg
    lam_c = np.linalg.eigvals(Ac)
    lam_d = np.log(np.linalg.eigvals(state_matrix(loop, 0, 0)).astype(complex)) / dt
    for lam in lam_c:
        nearest = lam_d[np.argmin(np.abs(lam_d - lam))]
        assert abs(nearest - lam) < 0.01 * abs(lam)


def test_zoh_and_semi_implicit_margins_agree(free_margin):
    zoh = delay_margin(coupled(integrator="zoh"), 400.0, ())
    assert zoh.rtt_ms == pytest.approx(free_margin.rtt_ms, rel=0.05)


def test_margin_decreases_as_the_coupling_stiffens():
    margins = [delay_margin(coupled(kp=kp), 600.0, ()).rtt_ms for kp in (1000, 2000, 4000)]
    assert None not in margins
    assert margins[0] > margins[1] > margins[2]


def test_stiff_wall_is_delay_independent_and_a_soft_one_is_not(free_margin):
    stiff = coupled(slave=WALL)
    assert loop_gain_peak(stiff) < 1.0  # Rouché: stable for every delay
    res = delay_margin(stiff, 300.0, (0.0, 150.0, 300.0))
    assert res.rtt_ms is None
    assert all(rho < 1.0 for _, rho in res.spectral_radius_by_rtt)
    soft = coupled(slave=replace(WALL, contact_stiffness_n_per_m=1000.0,
                                 contact_damping_n_s_per_m=10.0))
    assert loop_gain_peak(soft) > 1.0
    res = delay_margin(soft, 400.0, ())
    assert res.rtt_ticks is not None and res.rtt_ticks <= 400
    assert spectral_radius(soft, res.rtt_ticks) > 1.0 >= spectral_radius(soft, res.rtt_ticks - 1)


def test_force_feedback_destabilises_the_stiff_wall():
    """Fig. 6a's sensor feedback: the master feels k_f times the wall's stiffness. Small gains
    leave the wall delay-independent, large ones are unstable even at zero delay (the paper:
    "for large force feedback gains, instabilities have been observed")."""
    small = coupled(slave=WALL, force_feedback_gain=0.05)
    assert loop_gain_peak(small) < 1.0
    large = coupled(slave=WALL, force_feedback_gain=1.0)
    res = delay_margin(large, 50.0, (0.0, 20.0))
    assert res.rtt_ticks == 0 and res.zero_delay_radius > 1.0
    g = growth_per_tick(simulate(large, 1, 1, 4000), window=200)
    assert g == pytest.approx(spectral_radius(large, 2), rel=2e-3)
    assert g > 1.0


def test_side_tick_substeps_compose():
    side = SideAxis(2.0, 100.0, 3.0, 2e4, 50.0, substeps=4)
    A, B = side_tick(side, 1e-3)
    A1, B1 = side_tick(replace(side, substeps=1), 2.5e-4)
    A4, B4 = np.eye(2), np.zeros(2)
    for _ in range(4):
        A4, B4 = A1 @ A4, A1 @ B4 + B1
    np.testing.assert_allclose(A, A4)
    np.testing.assert_allclose(B, B4)


@pytest.mark.parametrize(("make", "name"), [
    (lambda: SideAxis(0.0), "mass_kg"),
    (lambda: SideAxis(1.0, spring_n_per_m=-1.0), "spring_n_per_m"),
    (lambda: SideAxis(1.0, substeps=0), "substeps"),
    (lambda: coupled(kp=float("nan")), "kp_master_n_per_m"),
    (lambda: coupled(period_s=0.0), "period_s"),
    (lambda: coupled(integrator="rk4"), "integrator"),
    (lambda: state_matrix(coupled(), -1, 3), "ticks"),
    (lambda: coupled(force_feedback_gain=-0.1), "force_feedback_gain"),
    (lambda: coupled(sensor_lowpass_hz=0.0), "sensor_lowpass_hz"),
])
def test_bad_input_names_the_argument(make, name):
    with pytest.raises(ValueError, match=name):
        make()
