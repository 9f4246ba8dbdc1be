"""sim_hw.interface through the simulated master: validation, clipping, unactuated joints."""

from __future__ import annotations

import numpy as np
import pytest

from sim_hw.interface import ArmHardware, ArmState
from sim_hw.joint_friction import FrictionConfig
from sim_hw.master_site import MASTER_HOME_Q, KraftMasterSim, MasterSiteConfig


@pytest.fixture(scope="module")
def master():
    sim = KraftMasterSim(MasterSiteConfig(friction=FrictionConfig(enabled=False)))
    yield sim
    sim.close()


def test_is_arm_hardware_with_model_limits(master):
    assert isinstance(master, ArmHardware)
    assert master.dof == 6
    np.testing.assert_array_equal(master.effort_limit_nm, master.model.effort_limit_nm)
    assert master.actuated.tolist() == [True] * 5 + [False]
    assert master.control_period_s == 0.001


@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros((6, 1)), [0, 0, 0, np.nan, 0, 0],
                                 [np.inf] * 6, "torque"])
def test_write_rejects_bad_torque_naming_tau(master, bad):
    with pytest.raises(ValueError, match="tau"):
        master.write(bad)


def test_write_clips_and_counts_ticks(master):
    master.reset()
    limit = master.effort_limit_nm
    master.write(np.zeros(6))
    assert master.clipped_ticks == 0
    master.write(np.array([100.0, -100.0, 0.0, 0.0, 0.0, 0.0]))
    master.write(np.array([0.0, 0.0, 0.5 * limit[2], 0.0, 0.0, 0.0]))
    master.write(np.array([0.0, 0.0, 0.0, -5.0, 0.0, 0.0]))
    assert master.clipped_ticks == 2
    np.testing.assert_allclose(master.torque_command, [0, 0, 0, -limit[3], 0, 0])
    master.reset()
    assert master.clipped_ticks == 0
    assert not master.torque_command.any()


def test_wrist_roll_torque_is_ignored(master):
    master.reset()
    master.write(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 5.0]))
    assert master.torque_command[5] == 0.0
    assert master.clipped_ticks == 0
    for _ in range(200):
        master.step()
    np.testing.assert_array_equal(master.read().q, MASTER_HOME_Q)


def test_state_is_frozen_and_ticks_count(master):
    master.reset()
    state = master.read()
    assert isinstance(state, ArmState)
    assert state.tick == 0
    assert state.wrench.shape == (6,)
    assert not state.wrench.any()
    with pytest.raises(ValueError):
        state.q[0] = 1.0
    with pytest.raises(AttributeError):
        state.tick = 3
    master.write(np.array([0.1, 0, 0, 0, 0, 0]))
    for _ in range(3):
        master.step()
    assert master.read().tick == 3
    assert master.read().q[0] > 0.0


def test_reset_to_q0_and_limits_checked(master):
    q0 = np.array([0.1, -0.2, 0.3, 0.0, 0.2, -0.5])
    master.reset(q0)
    np.testing.assert_allclose(master.read().q, q0, atol=1e-12)
    assert not master.read().qd.any()
    with pytest.raises(ValueError, match="q0"):
        master.reset(np.full(6, 3.0))
    with pytest.raises(ValueError, match="q0"):
        master.reset(np.zeros(7))
