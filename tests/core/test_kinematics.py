"""teleop_core.kinematics: Jacobians against finite differences of FK, and the A1 closed form."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from teleop_core.kinematics import kraft_jacobian_frame3, kraft_master, slave_arm

RNG = np.random.default_rng(20261213)
MODELS = {"kraft": kraft_master(), "iiwa": slave_arm()}


def random_q(model, n=25):
    return RNG.uniform(model.lower_rad, model.upper_rad, size=(n, model.dof))


def fd_jacobian(model, q, h=1e-6):
    """Central differences of FK: linear part from positions, angular from R(q+h) R(q-h)ᵀ."""
    J = np.zeros((6, model.dof))
    for i in range(model.dof):
        dq = np.zeros(model.dof)
        dq[i] = h
        Tp, Tm = model.fk(q + dq), model.fk(q - dq)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        J[3:, i] = Rotation.from_matrix(Tp[:3, :3] @ Tm[:3, :3].T).as_rotvec() / (2 * h)
    return J


@pytest.mark.parametrize("name", MODELS)
def test_jacobian_equals_finite_differences_of_fk(name):
    model = MODELS[name]
    for q in random_q(model):
        np.testing.assert_allclose(model.jacobian(q), fd_jacobian(model, q), atol=1e-6)


@pytest.mark.parametrize("name", MODELS)
def test_fk_is_a_rigid_transform(name):
    model = MODELS[name]
    for q in random_q(model, 5):
        T = model.fk(q)
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
        assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
        np.testing.assert_array_equal(T[3], [0, 0, 0, 1])


def test_kraft_closed_form_jacobian_in_frame3():
    model = MODELS["kraft"]
    for q in random_q(model):
        data = model.compute(q)
        R3 = data.R_base_joint[2]
        J3 = np.vstack([R3.T @ data.J_base[:3], R3.T @ data.J_base[3:]])
        np.testing.assert_allclose(kraft_jacobian_frame3(q), J3, atol=1e-9)


def test_kraft_home_pose_matches_dh_table():
    """At q = 0 (θ = 0, 90, −90, 0, 90, 0 deg) the tool lies at (a3 + d6, −d2, a2 + d4)."""
    T = MODELS["kraft"].fk(np.zeros(6))
    np.testing.assert_allclose(T[:3, 3], [0.203 + 0.114, -0.073, 0.178 + 0.084], atol=1e-12)
    np.testing.assert_allclose(T[:3, 2], [1.0, 0.0, 0.0], atol=1e-12)


def test_elbow_jacobian_equals_finite_differences():
    model = MODELS["iiwa"]
    h = 1e-6
    for q in random_q(model, 10):
        J = model.elbow_jacobian(q)
        fd = np.array(
            [
                (model.elbow_position(q + h * e) - model.elbow_position(q - h * e)) / (2 * h)
                for e in np.eye(model.dof)
            ]
        ).T
        np.testing.assert_allclose(J, fd, atol=1e-7)
        assert not np.any(J[:, 3:]), "joints distal to the elbow cannot move it"


@pytest.mark.parametrize(
    ("bad", "match"),
    [(np.zeros(5), "q: expected shape"), ([0, 0, np.nan, 0, 0, 0], "q: contains non-finite")],
)
def test_bad_joint_vector_raises_naming_argument(bad, match):
    with pytest.raises(ValueError, match=match):
        MODELS["kraft"].fk(bad)


def test_slave_has_an_elbow_and_master_does_not():
    with pytest.raises(ValueError, match="no elbow"):
        MODELS["kraft"].elbow_position(np.zeros(6))
    assert MODELS["iiwa"].elbow_position(np.zeros(7))[2] == pytest.approx(0.1575 + 0.2025 + 0.42)
