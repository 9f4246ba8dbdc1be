"""teleop_core.control: the stiffness laws against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teleop_core import euler_params as ep
from teleop_core.control import (
    CartesianGains,
    CouplingGains,
    LimitsConfig,
    MasterController,
    PoseTwist,
    SlaveController,
    coupling_error,
)
from teleop_core.kinematics import kraft_master, slave_arm
from teleop_core.mapping import WorkspaceMapping

RNG = np.random.default_rng(7)
GAINS = CouplingGains()
LOOSE = LimitsConfig(max_force_n=1e9, max_orientation_torque_nm=1e9)


def static_pose(model, q, mapping=None):
    T = model.fk(q)
    if mapping is not None:
        p, eps = mapping.map_pose(T)
    else:
        p, eps = T[:3, 3], ep.from_matrix(T[:3, :3])
    return PoseTwist(p, eps, np.zeros(3), np.zeros(3))


def independent_error(T_m, T_s):
    """e = [x_s − x_m; vector part of quat(R_mᵀ R_s)] with scipy, short rotation."""
    quat = (Rotation.from_matrix(T_m[:3, :3]).inv() * Rotation.from_matrix(T_s[:3, :3])).as_quat()
    quat = quat if quat[3] >= 0 else -quat
    return np.concatenate([T_s[:3, 3] - T_m[:3, 3], quat[:3]])


def near(model, q0, spread):
    return np.clip(q0 + RNG.uniform(-spread, spread, model.dof), model.lower_rad, model.upper_rad)


def test_slave_torque_is_gradient_of_coupling_potential():
    """τ_s = −(∂e/∂q_s)ᵀ K_ps e, with ∂e/∂q_s by finite differences of scipy's error."""
    slave = slave_arm()
    ctrl = SlaveController(slave, GAINS, limits=LOOSE)
    ctrl.k_damp = 0.0
    q0 = np.array([0.0, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0])
    for _ in range(10):
        q_s, q_t = near(slave, q0, 0.3), near(slave, q0, 0.3)
        T_m = slave.fk(q_t)
        peer = static_pose(slave, q_t)
        tick = ctrl.step(q_s, np.zeros(7), peer)
        h = 1e-6
        J_e = np.array(
            [
                (independent_error(T_m, slave.fk(q_s + h * d))
                 - independent_error(T_m, slave.fk(q_s - h * d))) / (2 * h)
                for d in np.eye(7)
            ]
        ).T
        e = independent_error(T_m, slave.fk(q_s))
        np.testing.assert_allclose(tick.error.e, e, atol=1e-12)
        np.testing.assert_allclose(tick.tau_law, -J_e.T @ (GAINS.slave.kp * e), atol=1e-6)


def test_master_torque_is_gradient_through_the_mapping():
    """τ_m = −(∂e/∂q_m)ᵀ K_pm e with the master mapped (scale, rotation) into the slave frame."""
    kraft, slave = kraft_master(), slave_arm()
    R = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    mapping = WorkspaceMapping(scale=1.5, R_slave_master=R).indexed(
        kraft.fk(np.zeros(6)), slave.fk(np.array([0.0, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0]))
    )
    ctrl = MasterController(kraft, GAINS.master_gains, mapping, LOOSE)
    q_peer = np.array([0.1, 0.5, 0.1, -1.3, 0.2, 1.0, 0.1])
    peer = static_pose(slave, q_peer)
    T_s = slave.fk(q_peer)

    def mapped(q):
        p, eps = mapping.map_pose(kraft.fk(q))
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = ep.to_matrix(eps), p
        return T

    for _ in range(10):
        q = near(kraft, np.zeros(6), 0.4)
        tick = ctrl.step(q, np.zeros(6), peer)
        h = 1e-6
        J_e = np.array(
            [
                (independent_error(mapped(q + h * d), T_s)
                 - independent_error(mapped(q - h * d), T_s)) / (2 * h)
                for d in np.eye(6)
            ]
        ).T
        e = independent_error(mapped(q), T_s)
        np.testing.assert_allclose(tick.tau_law, -J_e.T @ (GAINS.master_gains.kp * e), atol=1e-6)
        assert tick.tau[5] == 0.0  # wrist roll is not actuated


def test_zero_error_gives_zero_torque():
    slave = slave_arm()
    ctrl = SlaveController(slave, GAINS)
    q = np.array([0.2, 0.5, -0.1, -1.2, 0.3, 0.9, 0.4])
    tick = ctrl.step(q, np.zeros(7), static_pose(slave, q))
    np.testing.assert_allclose(tick.tau, 0.0, atol=1e-12)
    np.testing.assert_allclose(tick.error.e, 0.0, atol=1e-12)


@pytest.mark.parametrize("theta", np.linspace(0.1, np.pi - 0.01, 12))
def test_orientation_feedback_saturates_like_sine_of_half_angle(theta):
    """|K_o δε̂| = k_o sin(θ/2): bounded by k_o however large the error (paper, Discussion)."""
    k_o = GAINS.slave.stiffness_nm[0]
    axis = RNG.normal(size=3)
    axis /= np.linalg.norm(axis)
    m = PoseTwist(np.zeros(3), ep.IDENTITY, np.zeros(3), np.zeros(3))
    s = PoseTwist(np.zeros(3), ep.from_axis_angle(axis, theta), np.zeros(3), np.zeros(3))
    err = coupling_error(m, s)
    wrench = GAINS.slave.kp * err.e
    assert np.linalg.norm(wrench[3:]) == pytest.approx(k_o * np.sin(theta / 2), rel=1e-12)
    np.testing.assert_allclose(wrench[3:] / np.linalg.norm(wrench[3:]), axis, atol=1e-12)


def test_quaternion_sign_does_not_change_the_torque():
    slave = slave_arm()
    ctrl = SlaveController(slave, GAINS)
    q = np.array([0.2, 0.5, -0.1, -1.2, 0.3, 0.9, 0.4])
    peer = static_pose(slave, np.array([0.3, 0.6, 0.0, -1.1, 0.2, 0.8, 0.2]))
    flipped = PoseTwist(peer.position_m, -peer.eps, peer.linear_m_per_s, peer.angular_rad_per_s)
    a = ctrl.step(q, np.zeros(7), peer)
    b = ctrl.step(q, np.zeros(7), flipped)
    np.testing.assert_allclose(a.tau, b.tau, atol=1e-12)
    assert b.error.delta_eps4 >= 0.0


def test_damping_term_uses_w_times_angular_velocity_difference():
    """ė = [Δẋ; W(ω_s − ω_m)] (eq. 45) equals d e/dt along a short integrated motion."""
    eps_m, eps_s = ep.from_axis_angle([1, 2, 3], 0.7), ep.from_axis_angle([-1, 0, 2], 2.0)
    w_m, w_s = RNG.normal(size=3), RNG.normal(size=3)
    v_m, v_s = RNG.normal(size=3), RNG.normal(size=3)

    def err(t):
        def at(eps, w, v):
            R = Rotation.from_rotvec(w * t) * Rotation.from_quat(eps)
            return PoseTwist(v * t, R.as_quat(), v, w)

        return coupling_error(at(eps_m, w_m, v_m), at(eps_s, w_s, v_s))

    h = 1e-6
    fd = (err(h).e - err(-h).e) / (2 * h)
    np.testing.assert_allclose(err(0.0).e_dot, fd, atol=1e-6)


def test_stability_relation_is_enforced():
    bad = CartesianGains(stiffness_n_per_m=(100.0, 100.0, 100.0))
    with pytest.raises(ValueError, match="master: gains violate the stability relation"):
        CouplingGains(alpha=0.5, master=bad)
    ok = CouplingGains(alpha=0.5, master=bad, allow_unstable_gains=True)
    assert ok.master_gains.kp[0] == 100.0
    assert CouplingGains(alpha=0.5).master_gains.kp[0] == 0.5 * CouplingGains().slave.kp[0]


def test_negative_gain_is_rejected_naming_the_field():
    with pytest.raises(ValueError, match="stiffness_n_per_m"):
        CartesianGains(stiffness_n_per_m=(100.0, -1.0, 100.0))
    with pytest.raises(ValueError, match="alpha"):
        CouplingGains(alpha=0.0)


def test_torque_limit_is_applied_last_and_reported():
    kraft = kraft_master()
    ctrl = MasterController(kraft, GAINS.master_gains, limits=LOOSE)
    q = np.zeros(6)
    own = static_pose(kraft, q)
    far = PoseTwist(own.position_m + [0.3, 0.0, 0.0], own.eps, np.zeros(3), np.zeros(3))
    tick = ctrl.step(q, np.zeros(6), far)
    assert "torque" in tick.limits_active
    assert np.all(np.abs(tick.tau) <= kraft.effort_limit_nm + 1e-12)
    assert np.abs(tick.tau_law).max() > kraft.effort_limit_nm.max()
    assert tick.tau[5] == 0.0


def test_wrench_limit_caps_the_cartesian_force():
    kraft = kraft_master()
    ctrl = MasterController(kraft, GAINS.master_gains, limits=LimitsConfig(max_force_n=5.0))
    q = np.zeros(6)
    own = static_pose(kraft, q)
    far = PoseTwist(own.position_m + [0.0, 0.0, 0.2], own.eps, np.zeros(3), np.zeros(3))
    tick = ctrl.step(q, np.zeros(6), far)
    assert "wrench" in tick.limits_active
    assert np.linalg.norm(tick.wrench[:3]) == pytest.approx(5.0)


def test_bad_peer_pose_raises_naming_the_field():
    with pytest.raises(ValueError, match="eps: not a unit quaternion"):
        PoseTwist.checked(np.zeros(3), [0, 0, 0, 2.0], np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="linear_m_per_s: contains non-finite"):
        PoseTwist.checked(np.zeros(3), ep.IDENTITY, [0, np.inf, 0], np.zeros(3))


def test_fast_relative_and_w_equal_the_reference_functions():
    from teleop_core.control.pose import relative_and_w

    for _ in range(100):
        m = Rotation.random(random_state=RNG).as_quat()
        s = Rotation.random(random_state=RNG).as_quat()
        d, W = relative_and_w(m, s)
        np.testing.assert_allclose(d, ep.relative(m, s), atol=1e-15)
        np.testing.assert_allclose(W, ep.w_matrix(m, s), atol=1e-15)
