"""The compiled controller ticks (teleop_kernels) against teleop_core's numpy controllers.

Both are built by the services' own factories; the numpy ``step`` of the parent class is
the reference. Every output of a tick (torques before and after the limits, the own pose
and twist, e, ė, W, δε4, the limited wrench, which limits acted) must agree to 1e-12,
over random configurations, near the identity and near 180° of relative rotation (where
q ≡ −q flips the slave's quaternion), with and without a peer, at zero, partial and full
gain, and with every limit active.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from services.nodes import build
from teleop_config.cell import load_config
from teleop_core.control import MasterController, SlaveController
from teleop_core.control.joint_impedance import JointImpedance
from teleop_core.control.pose import PoseTwist
from teleop_kernels.controllers import CompiledMasterController, CompiledSlaveController
from teleop_kernels.held import held_torque

TOL = 1e-12
CFG = load_config(None, {})
MASTER = build.build_master_control(CFG).controller
SLAVE_NODE = build.build_slave_control(CFG)
SLAVE = SLAVE_NODE.controller


def _close(a, b, what: str) -> None:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, what
    scale = max(1.0, float(np.max(np.abs(b), initial=0.0)))
    assert np.allclose(a, b, rtol=0.0, atol=TOL * scale, equal_nan=True), (what, a, b)


def _same(compiled, reference) -> None:
    _close(compiled.tau, reference.tau, "tau")
    _close(compiled.tau_law, reference.tau_law, "tau_law")
    for field in ("position_m", "eps", "linear_m_per_s", "angular_rad_per_s"):
        _close(getattr(compiled.own, field), getattr(reference.own, field), field)
    assert (compiled.error is None) == (reference.error is None)
    if reference.error is not None:
        for field in ("e", "e_dot", "W", "delta_eps4"):
            _close(getattr(compiled.error, field), getattr(reference.error, field), field)
    _close(compiled.wrench, reference.wrench, "wrench")
    assert compiled.limits_active == reference.limits_active


def _peer(own: PoseTwist, rotvec, offset, twist) -> PoseTwist:
    """A peer pose near ``own``: moved by ``offset``, rotated by ``rotvec`` (scipy)."""
    eps = (Rotation.from_rotvec(rotvec) * Rotation.from_quat(own.eps)).as_quat()
    return PoseTwist(own.position_m + offset, eps, twist[:3], twist[3:])


def _q(model, fractions) -> np.ndarray:
    lo, hi = model.lower_rad, model.upper_rad
    return lo + (hi - lo) * np.asarray(fractions[: model.dof])


unit = st.floats(0.05, 0.95)
vec3 = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.array)
vec6 = st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6).map(np.array)
near_180 = st.floats(np.pi - 1e-3, np.pi - 1e-9)
angles = st.one_of(st.floats(0.0, 1e-6), st.floats(0.0, 3.0), near_180)
#: Against pybullet's float32 tool pose (~1e-7): closer to 180° than that, which way is
#: short is not defined by the reference itself.
angles_float32 = st.one_of(st.floats(0.0, 1e-6), st.floats(0.0, 3.0),
                           st.floats(np.pi - 1e-3, np.pi - 1e-5))


@settings(max_examples=150, deadline=None)
@given(st.lists(unit, min_size=7, max_size=7), st.lists(st.floats(-4.0, 4.0), min_size=7,
                                                        max_size=7),
       vec3, angles, vec3, vec6, st.sampled_from([0.0, 0.37, 1.0]), st.booleans())
def test_master_tick_matches_the_numpy_controller(fq, fqd, axis, angle, offset, twist, gain,
                                                  has_peer):
    q, qd = _q(MASTER.model, fq), np.asarray(fqd[: MASTER.model.dof])
    own = MasterController.step(MASTER, q, qd, None).own
    n = np.linalg.norm(axis)
    rotvec = axis / n * angle if n > 1e-9 else np.zeros(3)
    peer = _peer(own, rotvec, 0.05 * offset, twist) if has_peer else None
    reference = MasterController.step(MASTER, q, qd, peer, gain)
    _same(MASTER.step(q, qd, peer, gain), reference)


@settings(max_examples=150, deadline=None)
@given(st.lists(unit, min_size=7, max_size=7), st.lists(st.floats(-4.0, 4.0), min_size=7,
                                                        max_size=7),
       vec3, angles, vec3, vec6, st.sampled_from([0.0, 0.37, 1.0]), st.booleans(),
       st.booleans())
def test_slave_tick_matches_the_numpy_controller(fq, fqd, axis, angle, offset, twist, gain,
                                                 has_peer, with_extra):
    q, qd = _q(SLAVE.model, fq), np.asarray(fqd)
    grav = SLAVE_NODE.dynamics.torque(q)
    own = SlaveController.step(SLAVE, q, qd, None, grav).own
    n = np.linalg.norm(axis)
    rotvec = axis / n * angle if n > 1e-9 else np.zeros(3)
    peer = _peer(own, rotvec, 0.05 * offset, twist) if has_peer else None
    extra = 3.0 * np.sin(q) if with_extra else None
    reference = SlaveController.step(SLAVE, q, qd, peer, grav, gain, extra)
    _same(SLAVE.step(q, qd, peer, grav, gain, extra), reference)


def _indexed_rotated_master() -> CompiledMasterController:
    cfg = load_config(None, {"mapping.rotation_rpy_deg": [10.0, -20.0, 30.0]})
    ctl = build.build_master_control(cfg).controller
    q = _q(ctl.model, [0.3, 0.6, 0.4, 0.5, 0.7, 0.2])
    T_slave = np.eye(4)
    T_slave[:3, :3] = Rotation.from_rotvec([0.2, -0.1, 0.4]).as_matrix()
    T_slave[:3, 3] = [0.5, 0.1, 0.3]
    ctl.mapping = ctl.mapping.indexed(ctl.model.fk(q), T_slave)
    return ctl


def test_rotated_and_indexed_mapping_and_every_limit():
    ctl = _indexed_rotated_master()
    q = _q(ctl.model, [0.35, 0.55, 0.45, 0.5, 0.6, 0.3])
    own = MasterController.step(ctl, q, np.zeros(6), None).own
    far = _peer(own, [0.0, 2.5, 0.0], np.array([0.4, -0.3, 0.2]), np.zeros(6))
    fast = np.full(6, 50.0)  # beyond every joint's velocity limit
    for qd in (np.zeros(6), fast):
        reference = MasterController.step(ctl, q, qd, far)
        assert "wrench" in reference.limits_active
        _same(ctl.step(q, qd, far), reference)
    assert "velocity" in MasterController.step(ctl, q, fast, far).limits_active


def test_a_non_finite_state_gives_a_zero_command_on_both_paths():
    q = np.full(7, np.nan)
    grav = np.zeros(7)
    reference = SlaveController.step(SLAVE, q, np.zeros(7), None, grav)
    compiled = SLAVE.step(q, np.zeros(7), None, grav)
    assert np.array_equal(compiled.tau, np.zeros(7)) and "torque" in compiled.limits_active
    _same(compiled, reference)


PASSIVE = load_config(None, {"control.passivity.enabled": True,
                             "control.passivity.budget_cap_j": 0.002})


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.lists(unit, min_size=7, max_size=7), vec6, vec3, vec6,
                          st.sampled_from([0.0, 0.5, 1.0, 1.0]), st.booleans(),
                          st.floats(0.0, 0.05)), min_size=1, max_size=12))
def test_passivity_layer_in_the_kernel_matches_the_numpy_layer(ticks):
    """A sequence of ticks on both sides with the passivity layer on: the compiled tick
    against the numpy step of a twin controller, every tick (torque, wrench, the layer's
    energies and report), with idle ticks (no peer, zero gain), peer energies that rise and
    fall (a restart re-bases), and damping when the budget runs out (a small cap)."""
    master, master_ref = (build.build_master_control(PASSIVE).controller for _ in range(2))
    slave_node = build.build_slave_control(PASSIVE)
    slave, slave_ref = slave_node.controller, build.build_slave_control(PASSIVE).controller
    for fq, fqd, offset, twist, gain, has_peer, peer_e in ticks:
        for ctl, ref, numpy_step in ((master, master_ref, MasterController.step),
                                     (slave, slave_ref, SlaveController.step)):
            n = ctl.model.dof
            q, qd = _q(ctl.model, fq), 3.0 * np.asarray((list(fqd) * 2)[:n])
            own = ref.own_state(q, qd)[1]  # (a step would move the layer's state)
            peer = _peer(own, 0.3 * offset, 0.05 * offset, 2.0 * twist) if has_peer else None
            if n == 7:
                args = (q, qd, peer, slave_node.dynamics.torque(q), gain, None, peer_e)
            else:
                args = (q, qd, peer, gain, peer_e)
            reference, compiled = numpy_step(ref, *args), ctl.step(*args)
            _same(compiled, reference)
            for field in ("energy_in_j", "energy_out_j", "margin_j", "damping", "dissipated_j"):
                _close(getattr(compiled.passivity, field), getattr(reference.passivity, field),
                       field)
            assert compiled.passivity == ctl.passivity.last


def test_the_passivity_layer_damps_in_the_kernel_too():
    """Pushing energy out of a side without any from the peer: the kernel's layer damps
    (β > 0) and its torque differs from the undamped law's, as the numpy layer's does."""
    ctl = build.build_slave_control(PASSIVE).controller
    ref = build.build_slave_control(PASSIVE).controller
    q = _q(ctl.model, [0.5] * 7)
    grav = SLAVE_NODE.dynamics.torque(q)
    own = SlaveController.step(ref, q, np.zeros(7), None, grav).own
    peer = _peer(own, np.zeros(3), np.array([0.02, 0.0, 0.0]), np.zeros(6))
    qd = np.full(7, 0.4)
    for _ in range(3):  # the peer put no energy in (E_in,peer = 0)
        reference, compiled = SlaveController.step(ref, q, qd, peer, grav), ctl.step(
            q, qd, peer, grav)
        _same(compiled, reference)
    assert compiled.passivity.damping > 0.0 and reference.passivity.damping > 0.0


def test_other_configurations_run_the_numpy_step(monkeypatch):
    """Virtual walls, force feedback or Z-Y-Z coupling: the kernel does not apply, the
    numpy step runs (and so every feature keeps its own tests)."""
    calls = []
    original = MasterController.step
    monkeypatch.setattr(MasterController, "step",
                        lambda self, *a, **k: calls.append(1) or original(self, *a, **k))
    cfg = load_config(None, {"control.orientation": "euler_zyz"})
    ctl = build.build_master_control(cfg).controller
    assert isinstance(ctl, CompiledMasterController)
    calls.clear()
    ctl.step(_q(ctl.model, [0.5] * 6), np.zeros(6), None)
    assert calls == [1]
    ctl_default = build.build_master_control(CFG).controller
    calls.clear()
    ctl_default.step(_q(ctl_default.model, [0.5] * 6), np.zeros(6), None)
    assert calls == []  # the default tick never calls the numpy step


@pytest.mark.parametrize("factory", [build.build_master_control, build.build_slave_control])
def test_the_factories_build_compiled_controllers(factory):
    ctl = factory(CFG).controller
    assert isinstance(ctl, CompiledMasterController | CompiledSlaveController)


def test_one_compiled_specialization_serves_decoded_read_only_arrays():
    """A decoded message's arrays are read-only views: the controller must not make numba
    compile a second specialization for them at the first tick of a loop."""
    from teleop_kernels import tick as K

    MASTER.warm_up()
    SLAVE.warm_up()
    before = (len(K.master_tick.signatures), len(K.slave_tick.signatures))
    q = np.frombuffer(_q(MASTER.model, [0.5] * 6).tobytes())  # read-only, like a decode
    assert not q.flags.writeable
    MASTER.step(q, np.frombuffer(np.zeros(6).tobytes()), None)
    qs = np.frombuffer(_q(SLAVE.model, [0.5] * 7).tobytes())
    SLAVE.step(qs, np.frombuffer(np.zeros(7).tobytes()), None,
               np.frombuffer(np.zeros(7).tobytes()))
    assert (len(K.master_tick.signatures), len(K.slave_tick.signatures)) == before


@settings(max_examples=60, deadline=None)
@given(st.lists(unit, min_size=6, max_size=6), st.lists(st.floats(-2.0, 2.0), min_size=6,
                                                        max_size=6),
       st.lists(st.floats(-8.0, 8.0), min_size=6, max_size=6), vec3, angles_float32,
       st.sampled_from([0.0, 0.5, 1.0]), st.booleans())
def test_master_site_substep_matches_the_numpy_reference(fq, fqd, tau_cmd, axis, angle, grip,
                                                         push):
    """The compiled friction + hand torque of one physics step against the numpy form with
    pybullet's Jacobian and tool pose (float32 inside: 1e-5 relative)."""
    arm = _master_site()  # shared between examples: its state is set first, from q and qd
    q, qd = _q(arm.model, fq), np.asarray(fqd)
    for i, v in enumerate(q):  # the state the substep sees
        arm._client.resetJointState(arm._body, arm._joints[i], float(v), float(qd[i]))
    arm.write(np.asarray(tau_cmd))
    p, eps = arm.tool_pose()  # at q: the hand's target is `angle` away from the tool
    n = np.linalg.norm(axis)
    rotvec = axis / n * angle if n > 1e-9 else np.zeros(3)
    target_eps = (Rotation.from_rotvec(rotvec) * Rotation.from_quat(eps)).as_quat()
    arm.set_hand_target(p + 0.02 * axis, target_eps, 1.0)
    if grip == 0.0:
        arm.release_hand()
    arm.set_external_wrench(np.array([3.0, -2.0, 1.0, 0.1, 0.2, -0.1]) if push else np.zeros(6))
    compiled = arm._substep_torque(q, qd)
    hand = arm.hand_wrench
    reference = arm._substep_torque_numpy(q, qd)
    scale = max(1.0, float(np.max(np.abs(reference))))
    np.testing.assert_allclose(compiled, reference, rtol=0.0, atol=1e-5 * scale)
    np.testing.assert_allclose(hand, arm.hand_wrench, rtol=0.0, atol=1e-5 * max(
        1.0, float(np.max(np.abs(hand)))))


_SITE = []


def _master_site():
    from sim_hw.master_site import KraftMasterSim

    if not _SITE:
        _SITE.append(KraftMasterSim(CFG.master_site))
    return _SITE[0]


small = st.floats(-2.0, 2.0, allow_subnormal=False)


@settings(max_examples=150, deadline=None)
@given(st.lists(small, min_size=17 * 7, max_size=17 * 7), st.booleans())
def test_held_torque_matches_joint_impedance(values, at_reference):
    """The hardware's compiled held torque against JointImpedance.torque (numpy): within
    round-off off the reference, τ_ff bit for bit at it, on read-only wire views too."""
    n = 7
    v = np.asarray(values)
    tau, impedance, state = v[:n], v[n:15 * n], v[15 * n:]
    q, qd = (impedance[:n], impedance[n:2 * n]) if at_reference else (state[:n], state[n:])
    reference = JointImpedance.from_vector(impedance, n).torque(tau, q, qd)
    for arrays in ((tau, impedance, q, qd), tuple(_read_only(a) for a in (tau, impedance, q, qd))):
        held = held_torque(*arrays)
        _close(held, reference, "held torque")
        if at_reference:
            assert np.array_equal(held, tau) and held is not arrays[0]
    assert len(held_torque.signatures) == 1  # writable or not: the one compiled signature


def _read_only(a: np.ndarray) -> np.ndarray:
    a = np.frombuffer(a.tobytes())  # as the decoder's views are
    assert not a.flags.writeable
    return a
