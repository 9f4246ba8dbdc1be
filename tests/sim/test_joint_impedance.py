"""The coupling law held at the hardware (teleop_core.control.joint_impedance): the
linearisation against finite differences of the law, its wire form, and the closed loop of
a slave whose torques arrive a tick late (lockstep-deterministic, real pybullet)."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from services.nodes import build
from services.pose_links import DelayLine
from services.wire import StreamPublisher, torque_msg
from teleop_config.cell import load_config
from teleop_core.control.joint_impedance import JointImpedance, task_impedance
from teleop_core.control.pose import PoseTwist
from teleop_core.control.slave import SlaveController
from teleop_wire import (
    SCHEMA_VERSION,
    DecodeError,
    TorqueCommand,
    TorqueMode,
    decode,
    encode,
)

Q = np.array([0.1, 0.5, -0.2, -1.2, 0.3, 0.8, 0.2])


@pytest.fixture(scope="module")
def slave():
    return build.build_slave_control(load_config(None, {}, environ={}))


def _coupling(c, q, qd, peer):
    """The coupling torque alone (numpy reference: the law minus gravity and τ_red)."""
    tick = SlaveController.step(c, q, qd, peer, np.zeros(7))
    return tick.tau_law - c.redundancy(c.model.compute_unchecked(q), qd), tick


def test_the_held_law_is_the_couplings_linearisation(slave):
    """At equilibrium (e = 0): −∂τ/∂q = J_εᵀ K_p J_ε and −∂τ/∂q̇ = J_εᵀ K_v J_ε."""
    c = slave.controller
    qd = np.zeros(7)
    own = c.own_state(Q, qd)[1]
    peer = PoseTwist(own.position_m, own.eps, np.zeros(3), np.zeros(3))
    _, tick = _coupling(c, Q, qd, peer)
    imp = task_impedance(tick.J_eps, c.kp, c.kv, 1.0, Q, qd)
    K = imp.stiffness_factor.T @ imp.stiffness_factor
    D = imp.damping_factor.T @ imp.damping_factor
    h = 1e-6
    for j in range(7):
        dq = np.zeros(7)
        dq[j] = h
        col = (_coupling(c, Q + dq, qd, peer)[0] - _coupling(c, Q - dq, qd, peer)[0]) / (2 * h)
        np.testing.assert_allclose(-col, K[:, j], atol=1e-4 * np.abs(K).max())
        col = (_coupling(c, Q, qd + dq, peer)[0] - _coupling(c, Q, qd - dq, peer)[0]) / (2 * h)
        np.testing.assert_allclose(-col, D[:, j], atol=1e-6 * np.abs(D).max())


def test_the_compiled_tick_gives_the_same_jacobian(slave):
    c = slave.controller
    qd = np.linspace(-0.2, 0.2, 7)
    own = c.own_state(Q, qd)[1]
    peer = PoseTwist(own.position_m + [0.003, -0.002, 0.001], own.eps, np.zeros(3), np.zeros(3))
    tau_grav = slave.dynamics.torque(Q)
    compiled = c.step(Q, qd, peer, tau_grav)
    reference = SlaveController.step(c, Q, qd, peer, tau_grav)
    np.testing.assert_allclose(compiled.J_eps, reference.J_eps, rtol=0, atol=1e-12)


def test_a_held_command_only_pulls_back_and_is_exact_at_its_state():
    rng = np.random.default_rng(3)
    imp = JointImpedance(rng.normal(size=7), rng.normal(size=7), rng.normal(size=(6, 7)) * 30,
                         rng.normal(size=(6, 7)) * 5)
    tau = rng.normal(size=7)
    assert imp.torque(tau, imp.q_ref.copy(), imp.qd_ref.copy()) is tau
    for _ in range(200):
        dq, dqd = rng.normal(size=7), rng.normal(size=7)
        pull = imp.correction(imp.q_ref + dq, imp.qd_ref)
        assert dq @ pull <= 1e-9  # K_q = S_Kᵀ S_K ⪰ 0, whatever the factor
        assert dqd @ imp.correction(imp.q_ref, imp.qd_ref + dqd) <= 1e-9


def test_the_wire_form_round_trips_and_bad_values_are_named():
    rng = np.random.default_rng(4)
    imp = JointImpedance(rng.normal(size=7), rng.normal(size=7), rng.normal(size=(6, 7)),
                         rng.normal(size=(6, 7)))
    pub = StreamPublisher(None, "cell0/slave")
    msg = decode(encode(torque_msg(pub, 7, np.ones(7), impedance=imp)), TorqueCommand)
    assert msg.mode == TorqueMode.IMPEDANCE
    back = JointImpedance.from_vector(msg.impedance, msg.dof)
    for name in ("q_ref", "qd_ref", "stiffness_factor", "damping_factor"):
        np.testing.assert_array_equal(getattr(back, name), getattr(imp, name))
    bad = imp.as_vector()
    bad[30] = np.nan  # inside S_K
    header = dict(schema_version=SCHEMA_VERSION, sender_id="cell0/slave", seq=1, tick=0,
                  stamp_ns=0)
    with pytest.raises(ValueError, match=r"impedance\.stiffness_factor"):
        TorqueCommand(**header, tau=np.ones(7), mode=TorqueMode.IMPEDANCE, impedance=bad)
    with pytest.raises(ValueError, match="impedance"):
        TorqueCommand(**header, tau=np.ones(7), mode=TorqueMode.IMPEDANCE)
    plain = encode(torque_msg(pub, 8, np.ones(7)))
    forged = bytearray(plain)
    forged[65] = int(TorqueMode.IMPEDANCE)  # the mode says IMPEDANCE, the block is tau only
    with pytest.raises(DecodeError):
        decode(bytes(forged), TorqueCommand)


def _late_slave_loop(held: bool, late_ticks: int, ticks: int = 3000):
    """The reference loop, but each slave torque reaches its arm ``late_ticks`` late, through
    the wire and the hardware's rule (plain torque, or held with the law's linearisation)."""
    cfg = load_config(None, {"run": {"max_ticks": ticks}}, environ={})
    motion = build.motion_of(cfg)
    master_arm, slave_arm = build.build_master_arm(cfg, motion), build.build_slave_arm(cfg)
    master, slave = build.build_master_control(cfg), build.build_slave_control(cfg)
    to_slave, to_master = DelayLine(1), DelayLine(1)
    pub = StreamPublisher(None, "cell0/slave")
    queue: deque = deque()
    fastest, errors = 0.0, []
    try:
        for k in range(ticks):
            sm, ss = master_arm.read(), slave_arm.read()
            out_m = master.step(k, sm.q, sm.qd, to_master.at(k), master_arm.clutch)
            out_s = slave.step(k, ss.q, ss.qd, ss.wrench, to_slave.at(k))
            to_slave.push(out_m.pose_out)
            to_master.push(out_s.pose_out)
            queue.append(encode(torque_msg(pub, k, out_s.tau,
                                           impedance=out_s.impedance if held else None)))
            tau = slave.dynamics.torque(ss.q)  # before the first command: gravity only
            if len(queue) > late_ticks:
                msg = decode(queue.popleft(), TorqueCommand)
                tau = msg.tau
                if msg.mode == TorqueMode.IMPEDANCE:
                    tau = JointImpedance.from_vector(msg.impedance, msg.dof).torque(
                        msg.tau, ss.q, ss.qd)
            master_arm.apply(out_m.tau)
            slave_arm.apply(tau)
            if k >= 200:
                fastest = max(fastest, float(np.abs(ss.qd).max()))
                if out_s.control.error is not None:
                    errors.append(out_s.control.error.e[3:])
    finally:
        master_arm.arm.close()
        slave_arm.arm.close()
    return fastest, float(np.sqrt(np.mean(np.sum(np.square(errors), axis=1))))


@pytest.mark.slow
def test_a_slave_loop_a_tick_late_oscillates_and_the_held_law_keeps_it_as_in_lockstep():
    """A controller that answers after its hardware's deadline, tick after tick, adds a tick
    to the slave's own loop: its wrist oscillates (tens of rad/s). Held with the law's
    linearisation against the arm's fresh state, the loop is as without the delay."""
    base_speed, base_error = _late_slave_loop(held=True, late_ticks=0)
    plain_speed, plain_error = _late_slave_loop(held=False, late_ticks=1)
    held_speed, held_error = _late_slave_loop(held=True, late_ticks=2)
    assert base_speed < 1.0 and base_error < 0.005
    assert plain_speed > 5.0 and plain_error > 2 * base_error
    assert held_speed < 1.0 and held_error < 0.005
    assert held_error == pytest.approx(base_error, rel=0.1)
