"""The contact equilibrium error (teleop_core/safety/equilibrium.py, eq. 31): the slave's
coupling wrench at that error balances the environment's, and degenerate W is harmless."""

from __future__ import annotations

import numpy as np

from teleop_core import euler_params as ep
from teleop_core.control.pose import relative_and_w
from teleop_core.safety.equilibrium import equilibrium_error

KP = np.array([2000.0, 2000.0, 2000.0, 200.0, 200.0, 200.0])


def test_the_coupling_wrench_at_the_equilibrium_error_balances_the_contact():
    rng = np.random.default_rng(3)
    for _ in range(20):
        eps_m = ep.from_axis_angle(rng.normal(size=3), rng.uniform(0, 2.5))
        eps_s = ep.multiply(eps_m, ep.from_axis_angle(rng.normal(size=3), 0.2))
        _, W = relative_and_w(eps_m, eps_s)
        wrench = rng.normal(size=6) * [10, 10, 10, 1, 1, 1]
        e = equilibrium_error(wrench, W, KP)
        coupling = -np.concatenate([KP[:3] * e[:3], W.T @ (KP[3:] * e[3:])])
        assert np.allclose(coupling + wrench, 0.0, atol=1e-9)


def test_pushing_16_n_on_the_wall_is_8_mm_and_free_space_is_zero():
    W = 0.5 * np.eye(3)  # W at zero orientation error
    push = equilibrium_error(np.array([-16.0, 0, 0, 0, 0, 0]), W, KP)
    assert np.allclose(push, [-0.008, 0, 0, 0, 0, 0])
    assert np.allclose(equilibrium_error(np.zeros(6), W, KP), 0.0)


def test_a_singular_or_missing_w_leaves_out_the_orientation():
    wrench = np.array([-16.0, 0, 0, 1.0, 0, 0])
    for W in (np.zeros((3, 3)), np.full((3, 3), np.nan)):
        e = equilibrium_error(wrench, W, KP)
        assert e[0] == -0.008 and np.all(e[3:] == 0.0)
