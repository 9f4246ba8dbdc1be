"""The hot-path packers write exactly the bytes of ``encode`` (docs/protocol.md §2b-§4),
for every message the model accepts, one packer reused across messages as a loop does."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teleop_wire import JointState, PeerPose, TorqueCommand, TorqueMode, decode, encode
from teleop_wire.packers import JointStatePacker, PeerPosePacker, TorqueCommandPacker
from tests.core.test_messages import joint_states, peer_poses, torque_commands

_PACKERS: dict[tuple, object] = {}  # reused across examples: a packer keeps no state


def _packer(key: tuple, make):
    if key not in _PACKERS:
        _PACKERS[key] = make()
    return _PACKERS[key]


@settings(max_examples=300, deadline=None)
@given(joint_states())
def test_joint_state(msg: JointState):
    packer = _packer(("js", msg.sender_id, msg.dof),
                     lambda: JointStatePacker(msg.sender_id, msg.dof))
    out = packer.pack(msg.seq, msg.tick, msg.stamp_ns, msg.q, msg.qd, msg.wrench, msg.flags)
    assert out == encode(msg) and decode(out) == msg


@settings(max_examples=300, deadline=None)
@given(torque_commands())
def test_torque_command(msg: TorqueCommand):
    held = msg.mode == TorqueMode.IMPEDANCE
    packer = _packer(("tc", msg.sender_id, msg.dof, held),
                     lambda: TorqueCommandPacker(msg.sender_id, msg.dof, held))
    out = packer.pack(msg.seq, msg.tick, msg.stamp_ns, msg.tau, msg.mode, msg.impedance)
    assert out == encode(msg) and decode(out) == msg


@settings(max_examples=300, deadline=None)
@given(peer_poses())
def test_peer_pose(msg: PeerPose):
    packer = _packer(("pp", msg.sender_id), lambda: PeerPosePacker(msg.sender_id))
    out = packer.pack(msg.seq, msg.tick, msg.stamp_ns, msg.position_m, msg.eps,
                      msg.linear_velocity_m_per_s, msg.angular_velocity_rad_per_s, msg.wrench,
                      msg.energy_in_j, msg.echo_seq, msg.echo_stamp_ns, msg.state, msg.command)
    assert out == encode(msg) and decode(out) == msg


@given(st.sampled_from([(2**64, 0), (-1, 0), (1, 2**63), (1, -(2**63) - 1)]))
def test_what_does_not_fit_is_refused(seq_tick):
    seq, tick = seq_tick
    with pytest.raises(ValueError, match="wire range"):
        JointStatePacker("a/b", 2).pack(seq, tick, 0, np.zeros(2), np.zeros(2), np.zeros(6), 0)


def test_wrong_lengths_and_sender_ids_are_refused():
    packer = TorqueCommandPacker("cell/slave", 7, held=False)
    with pytest.raises(ValueError, match="shape"):
        packer.pack(1, 0, 0, np.zeros(6), TorqueMode.TORQUE)
    with pytest.raises(ValueError, match="impedance"):
        packer.pack(1, 0, 0, np.zeros(7), TorqueMode.TORQUE, np.zeros(98))
    with pytest.raises(ValueError, match="shape"):
        TorqueCommandPacker("cell/slave", 7, held=True).pack(
            1, 0, 0, np.zeros(7), TorqueMode.IMPEDANCE, np.zeros(97))
    with pytest.raises(ValueError, match="sender_id"):
        PeerPosePacker("x" * 33)


class _Capture:
    def put(self, payload: bytes) -> None:
        self.payload = payload


def test_the_services_hot_path_sends_the_models_bytes(monkeypatch):
    """services.wire's ``*_bytes`` against ``encode`` of its ``*_msg`` with the same header
    (the stamp pinned): JointState with its flags, TorqueCommand TORQUE and IMPEDANCE,
    PeerPose with and without an echo."""
    from services import wire
    from services.nodes.samples import PoseSample
    from sim_hw.interface import ArmState
    from teleop_core.control import PoseTwist
    from teleop_core.control.joint_impedance import JointImpedance
    from teleop_wire import PeerCommand, SafetyState

    monkeypatch.setattr(wire.time, "monotonic_ns", lambda: 123_456_789)
    rng = np.random.default_rng(1)
    state = ArmState(5, rng.normal(size=7), rng.normal(size=7), rng.normal(size=6))
    held = JointImpedance(*(rng.normal(size=s) for s in (7, 7, (6, 7), (6, 7))))
    pose = PoseSample(9, PoseTwist(rng.normal(size=3), np.array([0.0, 0.6, 0.0, 0.8]),
                                   rng.normal(size=3), rng.normal(size=3)),
                      rng.normal(size=6), SafetyState.ENGAGED, energy_in_j=0.25)
    echo = wire.pose_msg(wire.StreamPublisher(_Capture(), "c/master"), pose, None)
    cases = [
        (lambda p: wire.joint_state_bytes(p, state, True, 11, estop=True),
         lambda p: wire.joint_state_msg(p, state, True, 11, estop=True)),
        (lambda p: wire.joint_state_bytes(p, state), lambda p: wire.joint_state_msg(p, state)),
        (lambda p: wire.torque_bytes(p, 3, state.q), lambda p: wire.torque_msg(p, 3, state.q)),
        (lambda p: wire.torque_bytes(p, 3, state.q, held),
         lambda p: wire.torque_msg(p, 3, state.q, impedance=held)),
        (lambda p: wire.pose_bytes(p, pose, echo, PeerCommand.CLUTCH),
         lambda p: wire.pose_msg(p, pose, echo, PeerCommand.CLUTCH)),
        (lambda p: wire.pose_bytes(p, pose, None), lambda p: wire.pose_msg(p, pose, None)),
    ]
    for packed, model in cases:
        a, b = (wire.StreamPublisher(_Capture(), "c/slave") for _ in range(2))
        for _ in range(2):  # the packer is reused; seq moves on
            a.put(packed(a))
            b.put(model(b))
            assert a._pub.payload == b._pub.payload and a.seq == b.seq
