"""The simulated Kraft master: friction deadband (Fig. 3), the operator's hand, pybullet views."""

from __future__ import annotations

import numpy as np
import pydantic
import pytest

from sim_hw.joint_friction import FrictionConfig
from sim_hw.master_site import MASTER_HOME_Q, KraftMasterSim, MasterSiteConfig
from sim_hw.physics import PhysicsConfig
from teleop_core.euler_params import from_axis_angle, multiply, relative
from teleop_core.kinematics import kraft_master

STEPS_HALF_SECOND = 500


@pytest.fixture(scope="module")
def master():
    sim = KraftMasterSim()
    yield sim
    sim.close()


@pytest.fixture(scope="module")
def frictionless():
    sim = KraftMasterSim(MasterSiteConfig(friction=FrictionConfig(enabled=False)))
    yield sim
    sim.close()


def _hold(sim, tau, steps=STEPS_HALF_SECOND):
    sim.reset()
    sim.write(tau)
    for _ in range(steps):
        sim.step()
    return sim.read().q - MASTER_HOME_Q


def test_deadband_is_ten_percent_of_command_range_plus_stiction(master):
    limits = kraft_master().effort_limit_nm
    np.testing.assert_allclose(master.friction.deadband_nm[:5], 0.1 * limits[:5])
    np.testing.assert_allclose(master.deadband_nm[:5], 0.1 * limits[:5])


def test_drive_output_is_the_fig3_deadband(master):
    w = master.friction.deadband_nm
    tau = np.array([0.5 * w[0], -2.0 * w[1], 3.0 * w[2], 0.0, -w[4], 0.0])
    expected = np.array([0.0, -w[1], 2.0 * w[2], 0.0, 0.0, 0.0])
    np.testing.assert_allclose(master.friction.drive_output(tau), expected)


@pytest.mark.parametrize("joint", range(5))
def test_torque_below_deadband_does_not_move_joint(master, joint):
    tau = np.zeros(6)
    tau[joint] = 0.8 * master.deadband_nm[joint]
    dq = _hold(master, tau)
    assert abs(dq[joint]) < 1e-3


@pytest.mark.parametrize("joint", range(5))
def test_torque_above_deadband_moves_joint(master, joint):
    tau = np.zeros(6)
    tau[joint] = 1.5 * master.deadband_nm[joint]
    dq = _hold(master, tau)
    assert dq[joint] > 0.05


def test_friction_disabled_small_torque_moves(frictionless):
    tau = np.zeros(6)
    tau[0] = 0.8 * 0.6
    assert _hold(frictionless, tau, 100)[0] > 0.01


def test_per_joint_static_override():
    cfg = FrictionConfig(static_nm=(0.2, 0.2, 0.2, 0.05, 0.05, 0.0), actuator_deadband_fraction=0.0)
    with KraftMasterSim(MasterSiteConfig(friction=cfg)) as sim:
        np.testing.assert_allclose(sim.deadband_nm, cfg.static_nm)
        assert _hold(sim, np.array([0.3, 0, 0, 0, 0, 0]), 200)[0] > 0.01
    with pytest.raises(ValueError, match="static_nm"):
        KraftMasterSim(MasterSiteConfig(friction=FrictionConfig(static_nm=(0.1,) * 5)))


def test_config_rejects_unknown_fields():
    with pytest.raises(pydantic.ValidationError):
        FrictionConfig(deadband=0.1)
    with pytest.raises(pydantic.ValidationError):
        MasterSiteConfig(gravity=True)


def test_home_tool_pose_and_counterbalanced(master):
    master.reset()
    p, _ = master.tool_pose()
    np.testing.assert_allclose(p, [0.317, -0.073, 0.262], atol=1e-6)
    np.testing.assert_allclose(master.tool_twist(), np.zeros(6))
    for _ in range(200):  # no gravity: the unpowered arm stays where it is
        master.step()
    np.testing.assert_array_equal(master.read().q, MASTER_HOME_Q)


def test_mass_matrix_symmetric_positive(master):
    master.reset(np.array([0.2, 0.3, -0.4, 0.5, 0.6, 0.7]))
    M = master.mass_matrix()
    np.testing.assert_allclose(M, M.T, atol=1e-9)
    assert np.linalg.eigvalsh(M).min() > 0.0


def test_hand_pulls_tool_to_target(frictionless):
    sim = frictionless
    sim.reset()
    p0, e0 = sim.tool_pose()
    target_p = p0 + np.array([0.02, 0.01, -0.015])
    target_e = multiply(from_axis_angle([0.0, 1.0, 0.0], 0.2), e0)
    sim.set_hand_target(target_p, target_e, grip=1.0)
    for _ in range(1500):
        sim.step()
    p, e = sim.tool_pose()
    np.testing.assert_allclose(p, target_p, atol=5e-4)
    d = relative(e, target_e)
    assert 2.0 * np.linalg.norm(d[:3]) < 0.01
    assert np.linalg.norm(sim.tool_twist()) < 1e-2


def test_hand_released_applies_nothing(frictionless):
    sim = frictionless
    sim.reset()
    p0, e0 = sim.tool_pose()
    sim.set_hand_target(p0 + np.array([0.05, 0.0, 0.0]), e0, grip=0.0)
    for _ in range(100):
        sim.step()
    np.testing.assert_array_equal(sim.read().q, MASTER_HOME_Q)
    sim.set_hand_target(p0 + np.array([0.05, 0.0, 0.0]), e0, grip=1.0)
    sim.step()
    assert sim.hand_wrench[0] > 10.0
    sim.release_hand()
    sim.step()
    assert not sim.hand_wrench.any()


def test_external_wrench_is_mapped_with_jacobian_transpose(frictionless):
    """From rest, one physics step of a tool wrench F gives q̇ = dt M⁻¹ Jᵀ F."""
    sim = frictionless
    sim.reset(np.array([0.1, 0.2, -0.3, 0.2, 0.4, 0.3]))
    wrench = np.array([0.5, -1.0, 2.0, 0.02, 0.01, -0.03])
    expected = sim.control_period_s * np.linalg.solve(sim.mass_matrix(), sim.jacobian().T @ wrench)
    sim.set_external_wrench(wrench)
    sim.step()
    np.testing.assert_allclose(sim.read().qd, expected, rtol=1e-3, atol=1e-6)
    with pytest.raises(ValueError, match="wrench"):
        sim.set_external_wrench([0.0, 1.0])
    sim.reset()
    with pytest.raises(ValueError, match="grip"):
        sim.set_hand_target([0.3, 0.0, 0.2], [0, 0, 0, 1], grip=1.5)


def test_same_inputs_give_bit_identical_runs():
    def run():
        with KraftMasterSim() as sim:
            p0, e0 = sim.tool_pose()
            out = []
            for k in range(300):
                sim.set_hand_target(p0 + [0.03 * np.sin(0.02 * k), 0.01, 0.0], e0)
                sim.write(np.full(6, 0.3 * np.cos(0.05 * k)))
                sim.step()
                s = sim.read()
                out.append(np.concatenate([s.q, s.qd, sim.hand_wrench]))
            return np.array(out)

    a, b = run(), run()
    assert np.abs(a[:, :6]).max() > 0.01
    np.testing.assert_array_equal(a, b)


def test_substeps_advance_the_whole_control_period():
    """4 physics steps of 0.5 ms per 2 ms tick cover the same time as 1 ms ticks."""
    tau = np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
    qs = []
    for physics, ticks in [(PhysicsConfig(), 100),
                           (PhysicsConfig(physics_step_s=0.0005, control_period_s=0.002), 50)]:
        cfg = MasterSiteConfig(physics=physics, friction=FrictionConfig(enabled=False))
        with KraftMasterSim(cfg) as sim:
            assert sim.physics.substeps in (1, 4)
            sim.write(tau)
            for _ in range(ticks):
                sim.step()
            assert sim.read().tick == ticks
            qs.append(sim.read().q[0])
    assert qs[0] > 1e-3
    assert qs[1] == pytest.approx(qs[0], rel=0.02)
