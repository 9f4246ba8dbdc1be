"""sim_hw.physics: the control/physics period relation and the isolated clients."""

from __future__ import annotations

import pydantic
import pytest

from sim_hw.physics import PhysicsConfig, make_client


def test_defaults_one_substep():
    cfg = PhysicsConfig()
    assert cfg.physics_step_s == 0.001
    assert cfg.control_period_s == 0.001
    assert cfg.substeps == 1


@pytest.mark.parametrize(("step", "period", "n"), [(0.001, 0.004, 4), (0.0005, 0.001, 2),
                                                    (0.00025, 0.002, 8)])
def test_whole_multiples_give_substeps(step, period, n):
    assert PhysicsConfig(physics_step_s=step, control_period_s=period).substeps == n


@pytest.mark.parametrize(("step", "period"), [(0.001, 0.0015), (0.001, 0.0005), (0.0003, 0.001)])
def test_not_a_multiple_names_both_fields(step, period):
    with pytest.raises(pydantic.ValidationError) as info:
        PhysicsConfig(physics_step_s=step, control_period_s=period)
    msg = str(info.value)
    assert "control_period_s" in msg
    assert "physics_step_s" in msg


def test_unknown_field_rejected():
    with pytest.raises(pydantic.ValidationError, match="physics_dt"):
        PhysicsConfig(physics_dt=0.001)


def test_clients_are_isolated_and_configured():
    cfg = PhysicsConfig(physics_step_s=0.0005, control_period_s=0.001, solver_iterations=30)
    a = make_client(cfg)
    b = make_client(cfg, gravity_m_per_s2=(0.0, 0.0, 0.0))
    try:
        pa, pb = a.getPhysicsEngineParameters(), b.getPhysicsEngineParameters()
        assert pa["fixedTimeStep"] == pytest.approx(0.0005)
        assert pa["numSolverIterations"] == 30
        assert pa["gravityAccelerationZ"] == pytest.approx(-9.81)
        assert pb["gravityAccelerationZ"] == 0.0
        a.loadURDF("plane.urdf")
        assert a.getNumBodies() == 1
        assert b.getNumBodies() == 0
    finally:
        a.disconnect()
        b.disconnect()
