"""The simulated iiwa site: gravity model, wall/table contact and the wrist F/T sensor."""

from __future__ import annotations

import numpy as np
import pydantic
import pytest

from sim_hw.environment import EnvironmentConfig
from sim_hw.ft_sensor import (
    NOISE_BLOCK,
    FTSensor,
    FTSensorConfig,
    contact_wrench,
    sensed_contacts,
)
from sim_hw.gravity import GravityModel
from sim_hw.slave_site import SLAVE_HOME_Q, IiwaSlaveSim, SlaveSiteConfig

QUIET = FTSensorConfig(noise_std_n=0.0, noise_std_nm=0.0)


@pytest.fixture(scope="module")
def gravity():
    model = GravityModel.for_slave()
    yield model
    model.close()


@pytest.fixture(scope="module")
def slave():
    sim = IiwaSlaveSim(SlaveSiteConfig(ft_sensor=QUIET))
    yield sim
    sim.close()


def _orientation_error(eps, eps_des):
    """R_base_tool · 2δε̂ (vector part of ε_des ⊗ ε⁻¹, short way)."""
    a, b = eps_des, eps
    v = b[3] * a[:3] - a[3] * b[:3] - np.cross(a[:3], b[:3])
    return 2.0 * (v if a @ b >= 0.0 else -v)


def push(sim, gravity, direction, force_n, steps):
    """Force ``force_n`` along ``direction`` at the tool, impedance-held elsewhere."""
    u = np.asarray(direction, float)
    perp = np.eye(3) - np.outer(u, u)
    p0, e0 = sim.tool_pose()
    for _ in range(steps):
        state = sim.read()
        J = sim.jacobian(state.q)
        p, e = sim.tool_pose()
        v = J @ state.qd
        f = np.empty(6)
        f[:3] = force_n * u - 60.0 * v[:3] + perp @ (800.0 * (p0 - p))
        f[3:] = 30.0 * _orientation_error(e, e0) - 0.5 * v[3:]
        sim.write(gravity.torque(state.q) + J.T @ f - 1.0 * state.qd)
        sim.step()


def test_home_tool_pose_points_down(slave):
    slave.reset()
    p, eps = slave.tool_pose()
    np.testing.assert_allclose(p, [0.604, 0.0, 0.459], atol=2e-3)
    z_axis = np.array([2 * (eps[0] * eps[2] + eps[1] * eps[3]),
                       2 * (eps[1] * eps[2] - eps[0] * eps[3]),
                       1 - 2 * (eps[0] ** 2 + eps[1] ** 2)])
    assert z_axis @ [0.0, 0.0, -1.0] > 0.99
    wall = slave.config.environment.wall_x_m
    assert 0.10 <= wall - p[0] <= 0.15


def test_gravity_model_holds_the_arm_still(slave, gravity):
    slave.reset()
    for _ in range(1000):
        slave.write(gravity.torque(slave.read().q))
        slave.step()
    assert np.abs(slave.read().q - SLAVE_HOME_Q).max() < 1e-3
    slave.reset()
    for _ in range(200):  # without it the arm falls: gravity is on in this world
        slave.step()
    assert np.abs(slave.read().q - SLAVE_HOME_Q).max() > 0.05


def test_gravity_model_mass_matrix_matches_the_simulated_arm(slave, gravity):
    q = np.array([0.3, 0.5, -0.2, -1.2, 0.4, 0.9, 0.1])
    slave.reset(q)
    np.testing.assert_allclose(gravity.mass_matrix(q), slave.mass_matrix(), rtol=1e-9)
    with pytest.raises(ValueError, match="q"):
        gravity.torque(np.zeros(6))


@pytest.mark.parametrize(("direction", "env"), [
    ([1.0, 0.0, 0.0], EnvironmentConfig()),                     # the wall, in front (+x)
    ([0.0, 0.0, -1.0], EnvironmentConfig(wall_enabled=False)),  # the table, below
])
def test_ft_sensor_reads_the_contact_force(gravity, direction, env):
    with IiwaSlaveSim(SlaveSiteConfig(environment=env, ft_sensor=QUIET)) as sim:
        push(sim, gravity, direction, 20.0, 1800)
        f = sim.read().wrench[:3]
        u = np.asarray(direction)
        # Exerted by the environment on the tool: opposite to the push.
        assert f @ u == pytest.approx(-20.0, rel=0.02)
        assert np.linalg.norm(f - (f @ u) * u) < 0.1 * 20.0
        np.testing.assert_array_equal(sim.read().wrench, sim.raw_wrench)
        if direction[0] == 1.0:
            # Contact on the tool tip, below the tool point: M = r × F, r_z < 0, so M_y > 0
            # with an arm between the flange (0.045 m) and the tip's end (0.14 m).
            moment_arm = sim.read().wrench[4] / -f[0]
            assert 0.045 < moment_arm < 0.14


def test_no_contact_reads_zero(gravity):
    env = EnvironmentConfig(wall_enabled=False, table_enabled=False)
    with IiwaSlaveSim(SlaveSiteConfig(environment=env, ft_sensor=QUIET)) as sim:
        push(sim, gravity, [1.0, 0.0, 0.0], 20.0, 800)
        assert sim.tool_pose()[0][0] > 0.74  # beyond where the wall would be
        assert not sim.read().wrench.any()


def _noise(seed, cutoff=None, n=400):
    cfg = SlaveSiteConfig(ft_sensor=FTSensorConfig(noise_std_n=0.5, noise_std_nm=0.02, seed=seed,
                                                   lowpass_cutoff_hz=cutoff))
    with IiwaSlaveSim(cfg) as sim:
        gravity = GravityModel.for_slave(cfg)
        out = []
        for _ in range(n):
            sim.write(gravity.torque(sim.read().q))
            sim.step()
            out.append(sim.read().wrench)
        gravity.close()
        return np.array(out)


def test_ft_noise_deterministic_for_a_seed():
    a, b, c = _noise(7), _noise(7), _noise(8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    np.testing.assert_allclose(a[:, :3].std(), 0.5, rtol=0.15)
    np.testing.assert_allclose(a[:, 3:].std(), 0.02, rtol=0.15)
    assert _noise(7, cutoff=20.0)[:, :3].std() < 0.5 * a[:, :3].std()


def test_ft_noise_is_the_seeds_stream_one_sample_at_a_time():
    """Drawn in blocks, the noise is still the generator's stream of 6 per sample, across
    a block's end and after a reset."""
    cfg = FTSensorConfig(noise_std_n=0.5, noise_std_nm=0.02, seed=4)
    sensor = FTSensor(cfg, 1e-3)
    std = np.array([0.5] * 3 + [0.02] * 3)
    raw = np.arange(6.0)
    for _ in range(2):
        rng, y = np.random.default_rng(4), None
        for _ in range(NOISE_BLOCK + 10):
            x = raw + std * rng.standard_normal(6)
            y = x if y is None else y + 1.0 * (x - y)  # no low-pass: alpha = 1
            np.testing.assert_array_equal(sensor.measure(raw), y)
        sensor.reset()


def test_same_torques_give_bit_identical_runs(gravity):
    def run(sim):
        sim.reset()
        push(sim, gravity, [1.0, 0.0, 0.0], 30.0, 600)
        s = sim.read()
        return np.concatenate([s.q, s.qd, s.wrench])

    with IiwaSlaveSim() as first, IiwaSlaveSim() as second:
        a, b = run(first), run(second)
        again = run(first)  # reset from a state in contact with the wall
    assert abs(a[-6]) > 1.0  # the run ended in contact with the wall
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, again)


def test_environment_config_checks():
    with pytest.raises(pydantic.ValidationError, match="wall_top_z_m"):
        EnvironmentConfig(wall_top_z_m=0.1)
    with pytest.raises(pydantic.ValidationError, match="table_x_range_m"):
        EnvironmentConfig(table_x_range_m=(1.0, 0.5))
    with pytest.raises(pydantic.ValidationError):
        SlaveSiteConfig(gravity=False)


def _contact(rng, a: int, b: int, link_a: int, link_b: int) -> tuple:
    """A contact point in pybullet's layout: (flag, A, B, link A, link B, position on A,
    position on B, normal on B, distance, normal force, lateral 1, dir 1, lateral 2, dir 2)."""
    v = [tuple(rng.normal(size=3)) for _ in range(5)]
    return (0, a, b, link_a, link_b, v[0], v[1], v[2], -1e-3, *rng.normal(size=2), v[3],
            float(rng.normal()), v[4])


def test_contact_wrench_is_numpys_sum_bit_for_bit():
    """Against the sum written with numpy arrays and np.cross: only contacts on the sensed
    link from another body count, with the force's sign of the side the arm is on."""
    rng = np.random.default_rng(3)
    body, other, link = 1, 2, 7
    contacts = [_contact(rng, body, other, link, -1), _contact(rng, other, body, 0, link),
                _contact(rng, body, other, 3, 0),  # another link of the arm
                _contact(rng, body, body, link, 5),  # the arm on itself
                _contact(rng, other, body, 2, link)]
    point = rng.normal(size=3)
    expected = np.zeros(6)
    for pt, sign, pos in ((contacts[0], 1.0, 5), (contacts[1], -1.0, 6), (contacts[4], -1.0, 6)):
        n, d1, d2 = (np.asarray(pt[i]) for i in (7, 11, 13))
        f = sign * (pt[9] * n + pt[10] * d1 + pt[12] * d2)
        expected[:3] += f
        expected[3:] += np.cross(np.asarray(pt[pos]) - point, f)
    sensed = sensed_contacts(contacts, body, frozenset({link}))
    assert [s for s, _ in sensed] == [1.0, -1.0, -1.0]
    np.testing.assert_array_equal(contact_wrench(sensed, point), expected)
    assert not contact_wrench([], point).any()
