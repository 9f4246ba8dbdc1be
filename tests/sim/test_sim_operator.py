"""The operator's hand (eq. 48): signs, grip, orientation error, input checks."""

from __future__ import annotations

import numpy as np
import pydantic
import pytest
from scipy.spatial.transform import Rotation

from sim_hw.operator import HandConfig, HandModel

CFG = HandConfig(stiffness_n_per_m=300.0, damping_n_s_per_m=20.0, rot_stiffness_nm_per_rad=3.0,
                 rot_damping_nm_s_per_rad=0.15)
I4 = np.array([0.0, 0.0, 0.0, 1.0])


def test_translation_spring_and_damper_signs():
    hand = HandModel(CFG)
    w = hand.wrench([0.1, 0.0, 0.0], I4, 1.0, np.zeros(3), I4, [0.0, 0.5, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(w, [30.0, -10.0, 0.0, 0.0, 0.0, 0.0])


def test_grip_scales_and_zero_grip_is_no_force():
    hand = HandModel(CFG)
    args = ([0.1, 0.2, 0.3], Rotation.from_rotvec([0.1, 0.2, 0.0]).as_quat(), np.zeros(3), I4,
            np.ones(6))
    full = hand.wrench(args[0], args[1], 1.0, *args[2:])
    np.testing.assert_allclose(hand.wrench(args[0], args[1], 0.25, *args[2:]), 0.25 * full)
    assert not hand.wrench(args[0], args[1], 0.0, *args[2:]).any()


def test_orientation_error_is_two_eps_hat_in_base_frame():
    """Tool at R_c, target at R_c · Rot(k_c, θ): moment along the base-frame axis R_c k_c."""
    hand = HandModel(CFG)
    rng = np.random.default_rng(5)
    for _ in range(20):
        tool = Rotation.random(random_state=rng)
        k = rng.normal(size=3)
        k /= np.linalg.norm(k)
        theta = rng.uniform(0.01, 3.0)
        target = tool * Rotation.from_rotvec(theta * k)
        w = hand.wrench(np.zeros(3), target.as_quat(), 1.0, np.zeros(3), tool.as_quat(),
                        np.zeros(6))
        expected = 3.0 * 2.0 * np.sin(theta / 2.0) * tool.apply(k)
        np.testing.assert_allclose(w[3:], expected, atol=1e-12)
        assert not w[:3].any()


def test_orientation_error_takes_the_short_way_and_ignores_quaternion_sign():
    hand = HandModel(CFG)
    target = Rotation.from_rotvec([0.0, 0.0, 0.3]).as_quat()
    a = hand.wrench(np.zeros(3), target, 1.0, np.zeros(3), I4, np.zeros(6))
    b = hand.wrench(np.zeros(3), -target, 1.0, np.zeros(3), -I4, np.zeros(6))
    np.testing.assert_allclose(a, b, atol=1e-15)
    assert a[5] > 0.0
    far = Rotation.from_rotvec([0.0, 0.0, 3.5]).as_quat()  # 3.5 rad = −2.78 rad the short way
    assert hand.wrench(np.zeros(3), far, 1.0, np.zeros(3), I4, np.zeros(6))[5] < 0.0


def test_rotational_damping_opposes_angular_velocity():
    hand = HandModel(CFG)
    w = hand.wrench(np.zeros(3), I4, 1.0, np.zeros(3), I4, [0, 0, 0, 1.0, -2.0, 0.0])
    np.testing.assert_allclose(w[3:], [-0.15, 0.3, 0.0])


@pytest.mark.parametrize(("field", "value"), [("target_position", [0.0, 0.0]),
                                              ("tool_twist", [np.nan] * 6),
                                              ("tool_eps", [0.0, 0.0, 0.0, 2.0]),
                                              ("grip", 1.2), ("grip", -0.1)])
def test_bad_inputs_named(field, value):
    args = dict(target_position=np.zeros(3), target_eps=I4, grip=1.0, tool_pos=np.zeros(3),
                tool_eps=I4, tool_twist=np.zeros(6))
    args[field] = value
    with pytest.raises(ValueError, match=field):
        HandModel(CFG).wrench(**args)


def test_config_forbids_extra_and_negative():
    with pytest.raises(pydantic.ValidationError):
        HandConfig(stiffness=1.0)
    with pytest.raises(pydantic.ValidationError):
        HandConfig(damping_n_s_per_m=-1.0)
