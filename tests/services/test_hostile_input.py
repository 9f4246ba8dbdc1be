"""Hostile input on every receive path: nothing raises, nothing reaches a node, all counted.

The receive path of every service is ``Inbox`` (decode → filter → count → mailbox), fed from
Zenoh's callback thread. Here it is fed directly with fuzzed bytes (hypothesis) and with
targeted cases; together with tests/core/test_codec_fuzz.py more than 100 000 inputs. At the end,
well-formed messages with forged headers (seq, stamp) are injected through Zenoh into a
running lockstep cell (real processes): none is applied, the run equals the reference.
"""

from __future__ import annotations

import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from services.nodes.samples import PoseSample
from services.procs.inbox import Inbox
from services.wire import StreamPublisher, joint_state_msg, pose_msg, torque_msg
from teleop_core import euler_params as ep
from teleop_core.control import PoseTwist
from teleop_wire import (
    JointState,
    PeerPose,
    RejectionCounters,
    SafetyState,
    TorqueCommand,
    encode,
)
from teleop_wire.filter import CONFIRM_MESSAGES
from tests.support.configs import unique_prefix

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
@pytest.mark.slow
def test_random_bytes_never_raise_on_the_pose_path(data):
    _fuzz("pose", data)


@SETTINGS
@given(st.binary(max_size=400))
@pytest.mark.slow
def test_random_bytes_never_raise_on_the_torque_path(data):
    _fuzz("torque", data)


@SETTINGS
@given(st.binary(max_size=400))
@pytest.mark.slow
def test_random_bytes_never_raise_on_the_joint_state_path(data):
    _fuzz("joint", data)


@settings(max_examples=20_000, deadline=None)
@given(st.sampled_from(sorted(TYPES)), st.integers(0, 10_000), st.integers(0, 7),
       st.binary(min_size=1, max_size=8))
@pytest.mark.slow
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
    # the four held until the 5th confirmed the new track are delivered with it, in order
    assert [m.seq for _, m, _ in inbox.box.drain()] == [*range(1, 21), *range(1, 11)]
    assert counters.resyncs == 1 and counters.total() == 0
    assert "PeerPose from cell0/master: stream resynchronised" in caplog.text


# --------------------------------- forged headers injected into a running cell (real processes)

#: The forged headers of "Hostile input, round two", from the newest live (seq, stamp_ns)
#: seen on the stream: a stamp 1 s / 1 min / 50 min ahead (with seq 1 or seq + 1), a seq
#: jump to 2**63 or by 10**6, a seq reset with a current or an older stamp.
_MIN = 60 * 10**9
FORGED_HEADERS = {
    "stamp +1 s, seq 1": lambda seq, stamp: (1, stamp + 10**9),
    "stamp +1 min, seq 1": lambda seq, stamp: (1, stamp + _MIN),
    "stamp +50 min, seq 1": lambda seq, stamp: (1, stamp + 50 * _MIN),
    "stamp +1 s, seq + 1": lambda seq, stamp: (seq + 1, stamp + 10**9),
    "stamp +1 min, seq + 1": lambda seq, stamp: (seq + 1, stamp + _MIN),
    "stamp +50 min, seq + 1": lambda seq, stamp: (seq + 1, stamp + 50 * _MIN),
    "seq 2**63": lambda seq, stamp: (2**63, stamp + 1),
    "seq + 10**6": lambda seq, stamp: (seq + 10**6, stamp + 1),
    "seq reset, current stamp": lambda seq, stamp: (1, stamp + 1),
    "seq reset, older stamp": lambda seq, stamp: (1, stamp - 10**8),
}
#: Forged values: an arm that applied one of them would show it at once.
_FAR = np.array([0.9, 0.3, 0.2])
_TAU = 50.0
#: Live messages of the stream between two forgeries (more than the 20-tick watchdog).
_BETWEEN = 30


def _inject(config, hub: str, stream: str, done: list, errors: list):
    """The cell's ``control``: a Zenoh peer of the hub that watches ``stream`` and, once the
    cell runs, forges one message of each kind from the newest live one (same sender, correct
    CRC, forged seq/stamp and values), with ``_BETWEEN`` live messages between two."""
    import threading as _threading

    from services.transport import Transport, ZenohConfig
    from teleop_wire import decode

    side, name = stream.split("/", 1)

    def control(procs, run):
        cfg = config.transport.model_copy(update={"mode": "peer", "connect": [hub],
                                                  "listen": []})
        seen: list = []
        arrived = _threading.Condition()

        def on_live(payload: bytes) -> None:
            with arrived:
                seen.append(decode(bytes(payload)))
                arrived.notify_all()

        try:
            with Transport(ZenohConfig.model_validate(cfg.model_dump())) as transport:
                transport.subscribe(transport.key(side, name), on_live)
                pub = transport.publisher(transport.key(side, name))
                for kind, forge in FORGED_HEADERS.items():
                    with arrived:
                        n = len(seen)
                        if not arrived.wait_for(lambda n=n: len(seen) >= n + _BETWEEN, 60):
                            errors.append(f"{stream}: no live messages before {kind!r}")
                            return
                        newest = max(seen, key=lambda m: m.seq)
                    seq, stamp = forge(newest.seq, newest.stamp_ns)
                    values = ({"position_m": _FAR} if name == "pose"
                              else {"tau": np.full_like(newest.tau, _TAU)})
                    forged = newest.model_copy(update={"seq": seq, "stamp_ns": stamp, **values})
                    pub.put(encode(forged))
                    done.append(kind)
                with arrived:  # the stream goes on after the last forgery
                    n = len(seen)
                    arrived.wait_for(lambda: len(seen) >= n + _BETWEEN, 60)
        except Exception as exc:  # reported by the test, not lost in a thread
            errors.append(f"{stream}: {exc!r}")

    return control


@pytest.mark.timeout(300)
@pytest.mark.parametrize(("stream", "receiver"), [("master/pose", "slave"),
                                                  ("slave/hw/torque_cmd", "slave-hw")])
@pytest.mark.slow
def test_forged_headers_in_a_running_cell_change_nothing(stream, receiver, monkeypatch,
                                                          reference_records):
    """Each forged header of the issue, injected once into a lockstep run: it is rejected
    (counted), the stream goes on (no HOLD/FADE: the run's transitions are the reference's),
    no forged value reaches an arm (the records equal the reference bit for bit, or closely
    where a loaded machine made the lockstep slip; the slave's pose error never shows the
    forged target), the run completes."""

    from services import orchestrator
    from teleop_config.cell import load_config

    ticks = 1200
    # The torque stream on Zenoh, as between two machines (on the site link it never
    # crosses the network: docs/transport.md).
    config = load_config(overrides={"transport.prefix": unique_prefix(),
                                    "run.max_ticks": ticks,
                                    "transport.site_link": "zenoh"})
    port = orchestrator.free_port()
    monkeypatch.setattr(orchestrator, "free_port", lambda: port)  # to reach the hub
    done, errors = [], []
    run = orchestrator.run_cell(
        config, control=_inject(config, f"tcp/127.0.0.1:{port}", stream, done, errors))
    assert errors == [], errors
    assert done == list(FORGED_HEADERS), f"only {done} injected before the run ended"
    assert run.ok, (run.exit_codes, {k: v[-5:] for k, v in run.logs.items()})
    rejected = run.finals[receiver]["rejected"]
    dropped = rejected["out_of_order"] + rejected["duplicate"] - len(FORGED_HEADERS)
    # Each forgery is rejected. A legitimate sender starved for more than MAX_STAMP_GAP_NS
    # (these processes run under nice 19 on a shared machine) is resynchronised after
    # CONFIRM_MESSAGES of its messages, logged; nothing else is dropped.
    resyncs = sum("resynchronised" in line for line in run.logs[receiver])
    assert 0 <= dropped <= CONFIRM_MESSAGES * resyncs, (rejected, resyncs)
    reference = reference_records(config)
    rec, ref = run.records, reference
    differ = rec.equal(ref)
    if differ:
        # On a loaded machine the lockstep can slip: a controller whose peer is 2 ticks behind
        # goes on with an older pose (age_s/age_m then differ from the reference). That is
        # no forged value; the motion must then still be the reference's, closely.
        first = {n: int(np.argmax(np.any((rec[n] != ref[n]).reshape(ticks, -1), axis=1)))
                 for n in differ if n != "phase"}
        slipped = not (np.array_equal(rec["age_s"], ref["age_s"])
                       and np.array_equal(rec["age_m"], ref["age_m"]))
        assert slipped, f"records differ without a lockstep slip: first ticks {first}"
        assert np.abs(rec["x_s"] - ref["x_s"]).max() < 1e-3, first
        assert np.abs(rec["qd_s"] - ref["qd_s"]).max() < 0.05, first
    # The forged pose (0.9, 0.3, 0.2) m never became the slave's target: its pose error
    # stays what the reference run has (a forged target would make it about 0.5 m).
    err, err_ref = (np.linalg.norm(r["e_s"][:, :3], axis=1) for r in (rec, ref))
    assert err.max() <= err_ref.max() + 5e-3
    assert [vars(t) for t in rec.transitions] == [vars(t) for t in ref.transitions]
