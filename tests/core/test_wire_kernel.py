"""The compiled decode checks (teleop_kernels.wire) against ``teleop_wire.decode``, the
oracle: equal messages where the kernel accepts, and nothing the decoder refuses.

The corrupted messages have their CRC-32 trailer rewritten, so that a change reaches the
checks behind it (header, body prefix, bounds, quaternion, echo, energy)."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teleop_core.safety.states import SafetyState
from teleop_kernels.wire import HotDecoder
from teleop_wire import (
    DecodeError,
    JointState,
    PeerPose,
    RejectionCounters,
    SanityLimits,
    StreamFilter,
    TorqueCommand,
    TorqueMode,
    decode,
    encode,
    receive,
)
from tests.core.test_messages import joint_states, peer_poses, torque_commands

_MESSAGES = st.one_of(joint_states(), torque_commands(), peer_poses())


def _oracle(buf: bytes, cls, limits=None):
    try:
        return decode(buf, cls) if limits is None else decode(buf, cls, limits=limits)
    except DecodeError:
        return None


def _sealed(body: bytes) -> bytes:
    """``body`` with the CRC-32 trailer it needs."""
    return body + struct.pack("<I", zlib.crc32(body))


def _agree(buf: bytes, cls, sender: str, limits=None) -> object:
    """The kernel's answer, checked against the decoder's."""
    hot = HotDecoder(cls, sender) if limits is None else HotDecoder(cls, sender, limits)
    got = hot(buf)
    want = _oracle(buf, cls, limits)
    if got is not None:
        assert want is not None, "the kernel accepted what decode refuses"
        assert got == want and list(got.__dict__) == list(want.__dict__)
        assert all(not v.flags.writeable for v in got.__dict__.values()
                   if isinstance(v, np.ndarray))
    return got


def _usual(msg) -> bool:
    """Not one of the kernel's documented slow cases: a u64 field at 2⁶³ or above."""
    fields = (msg.seq, msg.stamp_ns, getattr(msg, "echo_seq", 0), getattr(msg, "echo_stamp_ns", 0))
    return max(fields) < 2**63


@settings(max_examples=300, deadline=None)
@given(_MESSAGES)
def test_every_valid_message_of_its_sender_is_decoded_as_decode_does(msg):
    buf = encode(msg)
    assert (_agree(buf, type(msg), msg.sender_id) is not None) == _usual(msg)
    assert HotDecoder(type(msg), msg.sender_id + "x")(buf) is None  # another sender: slow path


@settings(max_examples=600, deadline=None)
@given(_MESSAGES, st.data())
def test_a_changed_byte_is_never_accepted_unless_decode_accepts_it(msg, data):
    body = bytearray(encode(msg)[:-4])
    at = data.draw(st.integers(0, len(body) - 1))
    body[at] = data.draw(st.integers(0, 255))
    buf = _sealed(bytes(body))
    _agree(buf, type(msg), msg.sender_id)
    _agree(bytes(body) + encode(msg)[-4:], type(msg), msg.sender_id)  # the old trailer


@settings(max_examples=300, deadline=None)
@given(_MESSAGES, st.integers(-16, 16).filter(bool))
def test_a_longer_or_shorter_message_is_left_to_decode(msg, change):
    body = encode(msg)[:-4]
    body = body + bytes(change) if change > 0 else body[:change]
    assert HotDecoder(type(msg), msg.sender_id)(_sealed(body)) is None


@pytest.mark.parametrize("value", [100.0, np.nextafter(100.0, 200.0), -100.0, np.nan, np.inf])
def test_a_joint_position_on_and_beyond_its_bound(value):
    msg = JointState(sender_id="a/hw", seq=3, tick=2, stamp_ns=5, q=np.zeros(6),
                     qd=np.zeros(6))
    body = bytearray(encode(msg)[:-4])
    body[72:80] = struct.pack("<d", value)
    got = _agree(_sealed(bytes(body)), JointState, "a/hw")
    assert (got is not None) == (abs(value) <= 100.0)


@pytest.mark.parametrize("norm", [1.0, 1.0 + 0.9e-6, 1.0 + 1.1e-6, 1.1])
def test_the_quaternion_norm_at_the_tolerance(norm):
    limits = SanityLimits(unit_quaternion_tolerance=1e-6)
    msg = PeerPose(sender_id="a/b", seq=1, tick=1, stamp_ns=1, position_m=np.zeros(3),
                   eps=np.array([0.0, 0.0, 0.0, 1.0]), linear_velocity_m_per_s=np.zeros(3),
                   angular_velocity_rad_per_s=np.zeros(3), wrench=np.zeros(6),
                   state=SafetyState.ENGAGED)
    body = bytearray(encode(msg)[:-4])
    body[88 + 8 * 6:88 + 8 * 7] = struct.pack("<d", norm)  # ε4
    got = _agree(_sealed(bytes(body)), PeerPose, "a/b", limits)
    assert (got is not None) == (abs(norm - 1.0) <= 1e-6)


def test_a_limit_of_the_receiver_is_the_kernels_too():
    msg = TorqueCommand(sender_id="a/b", seq=1, tick=1, stamp_ns=1, tau=np.full(7, 50.0),
                        mode=TorqueMode.TORQUE)
    assert _agree(encode(msg), TorqueCommand, "a/b") is not None
    assert _agree(encode(msg), TorqueCommand, "a/b", SanityLimits(joint_torque_n_m=49.0)) is None


def test_big_seqs_and_other_types_are_left_to_decode():
    msg = JointState(sender_id="a/b", seq=2**63, tick=1, stamp_ns=1, q=np.zeros(2),
                     qd=np.zeros(2))
    assert HotDecoder(JointState, "a/b")(encode(msg)) is None and _oracle(encode(msg),
                                                                           JointState)
    assert HotDecoder(TorqueCommand, "a/b")(encode(msg.model_copy(update={"seq": 1}))) is None
    assert HotDecoder.of(JointState, None) is None and HotDecoder.of(JointState, "x" * 40) is None


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 40), st.integers(0, 60), st.booleans()), max_size=40))
def test_receive_with_the_kernel_counts_and_returns_what_receive_without_it_does(steps):
    """A stream of in-order, repeated, late, forged-sender and corrupted messages through two
    receivers, one with the kernel: the same messages come out, the same reasons are counted."""
    plain, fast = (StreamFilter(expected_type=JointState, expected_sender="a/hw")
                   for _ in range(2))
    counts = RejectionCounters(), RejectionCounters()
    hot = HotDecoder(JointState, "a/hw")
    for seq, stamp, corrupt in steps:
        msg = JointState(sender_id="a/hw" if seq % 7 else "a/other", seq=seq, tick=seq,
                         stamp_ns=stamp * 10**6, q=np.full(3, 0.1), qd=np.zeros(3))
        buf = encode(msg)
        if corrupt:
            buf = buf[:-1] + bytes([buf[-1] ^ 1])
        a = receive(buf, plain, counts[0])
        b = receive(buf, fast, counts[1], hot=hot)
        assert a == b
        assert counts[0].snapshot() == counts[1].snapshot()
    assert (plain.last_seq, plain.last_stamp_ns) == (fast.last_seq, fast.last_stamp_ns)


def _fixed_messages():
    z = np.zeros
    return [
        JointState(sender_id="a/hw", seq=9, tick=8, stamp_ns=7, q=z(7), qd=z(7)),
        TorqueCommand(sender_id="a/hw", seq=9, tick=8, stamp_ns=7, tau=z(7),
                      mode=TorqueMode.IMPEDANCE, impedance=z(98)),
        PeerPose(sender_id="a/hw", seq=9, tick=8, stamp_ns=7, position_m=z(3),
                 eps=np.array([0.0, 0.0, 0.0, 1.0]), linear_velocity_m_per_s=z(3),
                 angular_velocity_rad_per_s=z(3), wrench=z(6), state=SafetyState.ENGAGED,
                 echo_seq=3, echo_stamp_ns=4),
    ]


@pytest.mark.parametrize("msg", _fixed_messages(), ids=lambda m: type(m).__name__)
def test_every_header_and_prefix_byte_changed(msg):
    """Each byte before the floats, set to other values (the trailer rewritten)."""
    good = encode(msg)[:-4]
    floats_at = 88 if isinstance(msg, PeerPose) else 72
    hot = HotDecoder(type(msg), msg.sender_id)
    for at in range(floats_at):
        for value in {0, 1, 2, 0x7F, 0x80, 0xFF, good[at] ^ 1} - {good[at]}:
            buf = _sealed(good[:at] + bytes([value]) + good[at + 1:])
            got, want = hot(buf), _oracle(buf, type(msg))
            assert got is None or got == want, (at, value)
