"""The paper's claims, shown on the closed loop (one process, lockstep 1 kHz, real pybullet).

Each motion runs once per module (fixtures) and several tests read its records.
"""

from __future__ import annotations

import numpy as np
import pytest

from services.local import run_reference
from teleop_config.cell import load_config
from teleop_core.metrics import compute_metrics
from teleop_core.safety.states import SafetyState
from teleop_records.summary import build_summary, lyapunov_series, metrics_context

IDEAL_MASTER = {"master_site.friction.enabled": False, "control.preload": False}


def run(motion: str, **overrides):
    config = load_config(overrides={"run.motion": motion, **overrides})
    return config, run_reference(config)


def metrics(config, result):
    return build_summary(result.records, config, {})["metrics"]


@pytest.fixture(scope="module")
def free_space():
    return run("free_space")


@pytest.fixture(scope="module")
def contact_ideal():
    return run("wall_contact", **IDEAL_MASTER)


@pytest.mark.slow
def test_free_space_tracking_within_2mm_and_0p005(free_space):
    config, result = free_space
    m = metrics(config, result)
    assert m["position_rms_mm"] <= 2.0
    assert m["orientation_rms"] <= 0.005
    x_m = result.records["x_m"] / config.mapping.scale  # master tool, in master units
    speed = np.linalg.norm(np.diff(x_m, axis=0), axis=1) * 1000.0
    assert 0.07 <= speed[1000:].max() <= 0.2, "the operator moves at about 0.1 m/s"
    assert m["max_abs_torque_master"] <= 6.0


@pytest.mark.slow
def test_steady_contact_force_reflection_within_5pct(contact_ideal):
    config, result = contact_ideal
    m = metrics(config, result)
    assert m["force_reflection_error_pct"] <= 5.0
    rec = result.records
    hold = np.nonzero(rec.phase == "hold")[0]
    fc = np.linalg.norm(rec["wrench_s"][hold, :3], axis=1)
    assert fc.mean() > 5.0, "the slave really pushes on the wall"
    quarter = hold.size // 4
    early, late = fc[:quarter], fc[-quarter:]
    assert late.std() <= max(early.std(), 0.02 * fc.mean()), "no growing oscillation"


@pytest.mark.slow
def test_eq31_leaves_out_a_redundancy_term_that_is_negligible_here(contact_ideal):
    """Eq. (31) is the slave's equilibrium projected onto the task with the dynamically
    consistent inverse J̄ = M⁻¹Jᵀ(J M⁻¹ Jᵀ)⁻¹: K_ps e + F_ext + J̄ᵀ τ_red = 0; the paper (and
    the force-reflection metric) drop J̄ᵀ τ_red. Against the wall it is below 0.5 % of the
    contact force (0.007 % in the demo: docs/equations.md)."""
    from services.nodes import build
    from sim_hw.gravity import GravityModel

    config, result = contact_ideal
    rec = result.records
    hold = np.nonzero(rec.phase == "hold")[0]
    late = hold[hold.size // 2::20]
    ctl = build.build_slave_control(config).controller
    dyn = GravityModel.for_slave(config.slave_site)
    try:
        dropped = []
        for k in late:
            q, qd = rec["q_s"][k], rec["qd_s"][k]
            data = ctl.model.compute_unchecked(q)
            J, M_inv = data.J_base, np.linalg.inv(dyn.mass_matrix(q))
            J_bar = M_inv @ J.T @ np.linalg.inv(J @ M_inv @ J.T)
            dropped.append((J_bar.T @ ctl.redundancy(data, qd))[:3])
    finally:
        dyn.close()
    f_contact = np.linalg.norm(rec["wrench_s"][late, :3].mean(axis=0))
    assert f_contact > 5.0
    assert np.linalg.norm(np.mean(dropped, axis=0)) < 0.005 * f_contact


@pytest.mark.slow
def test_release_lyapunov_does_not_increase_and_system_rests():
    config, result = run("release")
    rec = result.records
    release = np.nonzero(rec.phase == "release")[0]
    L = lyapunov_series(rec, config, release)
    rise = np.max(L - np.minimum.accumulate(L))
    assert L[0] > 1e-3, "there is energy to dissipate when the operator lets go"
    assert rise <= 1e-3 * L[0] + 1e-6
    assert L[-1] < 0.1 * L[0]
    for qd in (rec["qd_m"], rec["qd_s"]):
        peak = np.abs(qd[release[:200]]).max()
        assert np.abs(qd[release[-200:]]).max() <= 0.1 * peak, "the motion dies out"


@pytest.mark.slow
def test_elbow_term_keeps_the_elbow_and_without_it_the_elbow_drifts(free_space):
    config, result = free_space
    with_term = metrics(config, result)["elbow_rms_mm"]
    _, off = run("free_space", **{"control.gains.elbow_stiffness_n_per_m": [0, 0, 0]})
    ctx = metrics_context(config)  # measure the drift in the same axes
    without = compute_metrics(off.records.arrays, off.records.phase, ctx)["elbow_rms_mm"]
    assert with_term <= 20.0
    assert without >= 2.0 * with_term


@pytest.mark.slow
def test_preload_function_halves_the_force_reflection_error_without_limit_cycle():
    with_plf = run("wall_contact")
    without = run("wall_contact", **{"control.preload": False})
    err_with = metrics(*with_plf)["force_reflection_error_pct"]
    err_without = metrics(*without)["force_reflection_error_pct"]
    assert err_with * 2.0 <= err_without
    rec = with_plf[1].records
    late = np.nonzero(rec.phase == "hold")[0][-1000:]
    assert np.abs(rec["qd_m"][late]).max() < 0.01, "no limit cycle in the held contact"


def _fig1(orientation: str):
    config = load_config(
        overrides={"run.motion": "fig1_rotation", "control.orientation": orientation}
    )
    law = []

    def on_tick(k, out_m, out_s):
        law.append(max(np.abs(out_m.control.tau_law).max(), np.abs(out_s.control.tau_law).max()))

    result = run_reference(config, on_tick=on_tick)
    return result, np.array(law)


@pytest.mark.slow
def test_fig1_euler_angles_demand_unbounded_torques_euler_parameters_stay_smooth():
    ep_run, ep_law = _fig1("euler_params")
    zyz_run, zyz_law = _fig1("euler_zyz")
    assert np.isfinite(ep_law).all() and ep_law.max() < 100.0
    assert zyz_law.max() > 1e6, "cosec(beta) near beta = 0 demands unbounded torques"
    limits = np.array([150, 150, 100, 100, 80, 30, 30])
    assert not (np.abs(ep_run.records["tau_s"]) >= limits - 1e-9).any()
    assert (np.abs(zyz_run.records["tau_s"]) >= limits - 1e-9).any(axis=1).sum() > 100
    rot = np.diff(ep_run.records["tau_s"], axis=0)
    assert np.abs(rot).max() < 1.0, "Euler-parameter torques change smoothly tick to tick"


@pytest.mark.slow
def test_same_motion_twice_is_bit_identical():
    overrides = {"run.max_ticks": 1500}
    _, a = run("demo", **overrides)
    _, b = run("demo", **overrides)
    assert a.records.equal(b.records) == []
    assert a.records["state_s"][-1] == SafetyState.ENGAGED
