"""Hostile input on every receive path: nothing raises, nothing reaches a node, all counted.

The receive path of every service is ``Inbox`` (decode → filter → count → mailbox), fed from
Zenoh's callback thread. Here it is fed directly with fuzzed bytes (hypothesis) and with
targeted cases; together with tests/test_codec_fuzz.py more than 100 000 inputs.
"""

from __future__ import annotations

import zlib

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from services.nodes.samples import PoseSample
from services.procs.runtime import Inbox
from services.wire import StreamPublisher, joint_state_msg, pose_msg, torque_msg
from teleop_core import euler_params as ep
from teleop_core.control import PoseTwist
from teleop_core.messages import (
    JointState,
    PeerPose,
    RejectionCounters,
    SafetyState,
    TorqueCommand,
    encode,
)

SETTINGS = settings(max_examples=20_000, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


class _Sink:
    def __init__(self) -> None:
        self.payloads: list[bytes] = []

    def put(self, payload: bytes) -> None:
        self.payloads.append(payload)


def _publisher(sender="cell0/master"):
    return StreamPublisher(_Sink(), sender)


def _valid(kind: str, pub=None, tick: int = 5):
    pub = pub or _publisher()
    if kind == "pose":
        pose = PoseTwist(np.array([0.5, 0.0, 0.4]), ep.IDENTITY, np.zeros(3), np.zeros(3))
        return pose_msg(pub, PoseSample(tick, pose, np.zeros(6), SafetyState.ENGAGED), None)
    if kind == "torque":
        return torque_msg(pub, tick, np.zeros(7))
    state = type("S", (), {"tick": tick, "q": np.zeros(7), "qd": np.zeros(7),
                           "wrench": np.zeros(6)})
    return joint_state_msg(pub, state)


TYPES = {"pose": PeerPose, "torque": TorqueCommand, "joint": JointState}


def _inbox(kind: str, sender="cell0/master"):
    counters = RejectionCounters()
    return Inbox(TYPES[kind], counters, fifo=True, expected_sender=sender), counters


def _fuzz(kind: str, data: bytes) -> None:
    inbox, counters = _inbox(kind)
    inbox(data)  # must not raise
    got = inbox.box.drain()
    if got:
        assert encode(got[0][1]) == bytes(data), "only a valid message passes, unchanged"
    else:
        assert counters.total() == 1


@SETTINGS
@given(st.binary(max_size=400))
def test_random_bytes_never_raise_on_the_pose_path(data):
    _fuzz("pose", data)


@SETTINGS
@given(st.binary(max_size=400))
def test_random_bytes_never_raise_on_the_torque_path(data):
    _fuzz("torque", data)


@SETTINGS
@given(st.binary(max_size=400))
def test_random_bytes_never_raise_on_the_joint_state_path(data):
    _fuzz("joint", data)


@settings(max_examples=20_000, deadline=None)
@given(st.sampled_from(sorted(TYPES)), st.integers(0, 10_000), st.integers(0, 7),
       st.binary(min_size=1, max_size=8))
def test_mutated_valid_messages_are_rejected_or_pass_intact(kind, pos, bit, tail):
    buf = bytearray(encode(_valid(kind)))
    buf[pos % len(buf)] ^= 1 << bit
    _fuzz(kind, bytes(buf))
    _fuzz(kind, bytes(buf[: pos % len(buf)]))  # truncated
    _fuzz(kind, bytes(buf) + tail)  # oversized


def test_wrong_cell_or_service_is_rejected_as_wrong_sender():
    inbox, counters = _inbox("pose", sender="cell0/master")
    for sender in ("cell1/master", "cell0/slave", "intruder"):
        inbox(encode(_valid("pose", _publisher(sender))))
    assert inbox.box.drain() == []
    assert counters.snapshot()["wrong_sender"] == 3


def test_replayed_capture_of_valid_poses_is_rejected():
    pub = _publisher()
    capture = [encode(_valid("pose", pub, tick)) for tick in range(10)]
    inbox, counters = _inbox("pose")
    for payload in capture:
        inbox(payload)
    assert len(inbox.box.drain()) == 10
    for payload in capture:
        inbox(payload)
    assert inbox.box.drain() == []
    assert counters.snapshot()["duplicate"] == 10


def test_non_finite_and_non_unit_values_never_reach_the_mailbox():
    good = bytearray(encode(_valid("pose")))
    inbox, counters = _inbox("pose")
    for value in (np.nan, np.inf, 1e300):
        bad = bytearray(good)
        bad[88:96] = np.float64(value).tobytes()  # position_m[0] (docs/protocol.md 4.3)
        inbox(bytes(bad))  # as corrupted in transit: the checksum no longer matches
        body = bytes(bad[:-4])  # as crafted by a sender, with a matching checksum
        inbox(body + zlib.crc32(body).to_bytes(4, "little"))
    assert inbox.box.drain() == []
    snap = counters.snapshot()
    assert snap["undecodable"] == 3
    assert snap["non_finite"] == 2 and snap["out_of_range"] == 1


# ------------------------------------------- forged seq/stamp ("Hostile input, round two")

def test_inbox_logs_and_counts_a_resync(caplog):
    pub = _publisher()
    inbox, counters = _inbox("pose")
    for tick in range(20):
        inbox(encode(_valid("pose", pub, tick)))
    restarted = _publisher()  # a new incarnation: seq from 1 again
    with caplog.at_level("WARNING", logger="services.procs.runtime"):
        for tick in range(20, 30):
            inbox(encode(_valid("pose", restarted, tick)))
    assert [m.seq for _, m, _ in inbox.box.drain()] == [*range(1, 21), *range(5, 11)]
    assert counters.resyncs == 1 and counters["out_of_order"] == 4
    assert "PeerPose from cell0/master: stream resynchronised" in caplog.text
