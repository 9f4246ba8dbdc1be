"""Preload function, deadband and joint friction (Figs. 3-5)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from teleop_core.friction import Deadband, JointFriction, PreloadFunction, kraft_default_preload
from tests.support.strategies import PROPERTY

LIMITS = (10.0, 12.0, 8.0, 2.0, 2.0, 0.5)
torques = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False)
joint_torques = st.lists(torques, min_size=6, max_size=6).map(np.array)


def test_kraft_default_preload_fractions():
    plf = kraft_default_preload(LIMITS)
    np.testing.assert_allclose(plf.preload_nm, [1.0, 1.2, 0.8, 0.1, 0.1, 0.0])
    np.testing.assert_allclose(plf.threshold_nm, np.array(LIMITS) * 0.01)
    assert plf.n_joints == 6
    # joint 6 (wrist roll, unactuated) passes the command through unchanged
    out = plf(np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.3]))
    assert out[5] == 0.3


def test_plf_adds_preload_in_direction_of_command():
    plf = PreloadFunction(preload_nm=(1.0, 0.5), threshold_nm=0.1)
    np.testing.assert_allclose(plf([2.0, -3.0]), [3.0, -3.5])
    np.testing.assert_allclose(plf([0.1, -0.1]), [1.1, -0.6])  # at the threshold: full preload
    np.testing.assert_allclose(plf([0.05, -0.05]), [0.55, -0.3])  # linear blend inside
    np.testing.assert_array_equal(plf([0.0, 0.0]), [0.0, 0.0])


def test_ideal_plf_without_threshold_switches_at_zero():
    plf = PreloadFunction(preload_nm=(1.0,))
    assert plf.threshold_nm == (0.0,)
    np.testing.assert_allclose(plf([[1e-12], [-1e-12], [0.0]]), [[1.0], [-1.0], [0.0]])


@PROPERTY
@given(joint_torques)
def test_deadband_undoes_plf_outside_blend_zone(tau):
    plf = kraft_default_preload(LIMITS)
    db = Deadband(width_nm=plf.preload_nm)
    out = db(plf(tau))
    outside = ~plf.in_blend_zone(tau)
    np.testing.assert_allclose(out[outside], tau[outside], rtol=0, atol=1e-12)
    inside = ~outside
    assert np.all(np.abs(out[inside]) <= np.abs(tau[inside]) + 1e-15)  # inside: attenuated


@PROPERTY
@given(joint_torques, joint_torques)
def test_plf_is_odd_continuous_and_monotone(a, b):
    plf = kraft_default_preload(LIMITS)
    np.testing.assert_allclose(plf(-a), -plf(a), atol=0)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    assert np.all(plf(hi) >= plf(lo))
    t = np.array(plf.threshold_nm)
    below, above = plf(t * (1 - 1e-12)), plf(t)
    np.testing.assert_allclose(below, above, atol=1e-9)  # no jump at the blend edge


def test_plf_is_vectorised_over_batches():
    plf = kraft_default_preload(LIMITS)
    batch = np.linspace(-5, 5, 60).reshape(10, 6)
    np.testing.assert_allclose(plf(batch), np.stack([plf(row) for row in batch]))


def test_deadband_fig3_shape():
    db = Deadband(width_nm=(1.0, 0.0))
    np.testing.assert_allclose(db([0.5, 0.5]), [0.0, 0.5])
    np.testing.assert_allclose(db([-0.99, -2.0]), [0.0, -2.0])
    np.testing.assert_allclose(db([3.0, 3.0]), [2.0, 3.0])
    np.testing.assert_allclose(db([-3.0, 0.0]), [-2.0, 0.0])


def test_models_are_frozen_values():
    plf = PreloadFunction(preload_nm=[1.0, 2.0], threshold_nm=[0.1, 0.1])
    assert plf == PreloadFunction(preload_nm=(1.0, 2.0), threshold_nm=0.1)
    assert hash(plf) == hash(PreloadFunction(preload_nm=(1.0, 2.0), threshold_nm=0.1))
    with pytest.raises(AttributeError):
        plf.preload_nm = (0.0, 0.0)  # type: ignore[misc]
    with pytest.raises(ValueError):
        plf._p[0] = 5.0  # read-only cache


# ---------------------------------------------------------------- joint friction

FRICTION = JointFriction(
    static_nm=(0.5, 0.3),
    coulomb_nm=(0.3, 0.2),
    viscous_nm_s_per_rad=(0.1, 0.05),
    velocity_threshold_rad_s=0.01,
)


def test_friction_sliding_opposes_motion():
    tau = FRICTION.torque([1.0, -2.0], [0.0, 0.0])
    np.testing.assert_allclose(tau, [-0.4, 0.3])


def test_friction_stiction_holds_then_breaks_away():
    np.testing.assert_allclose(FRICTION.torque([0.0, 0.005], [0.2, -0.1]), [-0.2, 0.1])
    np.testing.assert_allclose(FRICTION.torque([0.0, 0.0], [2.0, -2.0]), [-0.5, 0.3])


@PROPERTY
@given(
    st.lists(st.floats(-5, 5), min_size=2, max_size=2).map(np.array),
    st.lists(torques, min_size=2, max_size=2).map(np.array),
)
def test_friction_dissipates_when_sliding(qd, tau):
    f = FRICTION.torque(qd, tau)
    sliding = np.abs(qd) > 0.01
    assert np.all(f[sliding] * qd[sliding] <= 0.0)
    assert np.all(np.abs(f[~sliding]) <= np.array(FRICTION.static_nm)[~sliding])


# ---------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("field", "make"),
    [
        ("preload_nm", lambda: PreloadFunction(preload_nm=(1.0, -0.1))),
        ("preload_nm", lambda: PreloadFunction(preload_nm=(1.0, np.nan))),
        ("preload_nm", lambda: PreloadFunction(preload_nm=())),
        ("preload_nm", lambda: PreloadFunction(preload_nm=[[1.0]])),
        ("preload_nm", lambda: PreloadFunction(preload_nm=("a",))),
        ("threshold_nm", lambda: PreloadFunction(preload_nm=(1.0, 1.0), threshold_nm=(0.1,))),
        ("threshold_nm", lambda: PreloadFunction(preload_nm=(1.0,), threshold_nm=-1.0)),
        ("threshold_nm", lambda: PreloadFunction(preload_nm=(1.0,), threshold_nm=np.inf)),
        ("width_nm", lambda: Deadband(width_nm=(-1.0,))),
        ("torque_limits_nm", lambda: kraft_default_preload((1.0,) * 5)),
        ("torque_limits_nm", lambda: kraft_default_preload((1.0,) * 5 + (np.nan,))),
        ("threshold_fraction", lambda: kraft_default_preload(LIMITS, threshold_fraction=-0.1)),
        ("coulomb_nm", lambda: JointFriction((1.0, 1.0), (1.0,), (0.0, 0.0))),
        ("viscous_nm_s_per_rad", lambda: JointFriction((1.0,), (1.0,), (-0.1,))),
        ("velocity_threshold_rad_s", lambda: JointFriction((1.0,), (1.0,), (0.1,), np.nan)),
        ("static_nm", lambda: JointFriction((-1.0,), (1.0,), (0.1,))),
    ],
)
def test_bad_parameters_raise_naming_field(field, make):
    with pytest.raises(ValueError, match=rf"^{field}:"):
        make()


@pytest.mark.parametrize(
    ("name", "call"),
    [
        ("tau_cmd", lambda: kraft_default_preload(LIMITS)(np.zeros(5))),
        ("tau_cmd", lambda: kraft_default_preload(LIMITS)([0, 0, 0, 0, np.nan, 0])),
        ("tau_cmd", lambda: kraft_default_preload(LIMITS)(1.0)),
        ("tau", lambda: Deadband((1.0, 1.0))([np.inf, 0.0])),
        ("qd_rad_s", lambda: FRICTION.torque([0.0], [0.0, 0.0])),
        ("tau_applied_nm", lambda: FRICTION.torque([0.0, 0.0], [np.nan, 0.0])),
    ],
)
def test_bad_inputs_raise_naming_argument(name, call):
    with pytest.raises(ValueError, match=rf"^{name}:"):
        call()
