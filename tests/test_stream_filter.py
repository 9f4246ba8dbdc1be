"""Receive-side filtering: duplicates, reordering, replays, staleness, senders, counting."""

from __future__ import annotations

import threading

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teleop_core.messages import (
    DECODE_REASONS,
    FILTER_REASONS,
    REASONS,
    JointState,
    PeerPose,
    RejectionCounters,
    SafetyState,
    StreamFilter,
    TorqueCommand,
    TorqueMode,
    encode,
    receive,
)


def cmd(seq: int, tick: int | None = None, stamp_ns: int | None = None, sender: str = "ctl"):
    """A TorqueCommand whose tick and stamp follow its seq unless given."""
    return TorqueCommand(
        sender_id=sender,
        seq=seq,
        tick=seq if tick is None else tick,
        stamp_ns=1000 * seq if stamp_ns is None else stamp_ns,
        tau=[0.0, 1.0],
        mode=TorqueMode.TORQUE,
    )


def reasons(stream_filter: StreamFilter, msgs, **now) -> list[str | None]:
    return [stream_filter.check(m, **now).reason for m in msgs]


def test_in_order_messages_are_accepted():
    f = StreamFilter()
    assert all(f.check(cmd(s)) for s in (1, 2, 3, 10, 11))
    assert f.accepted == 5 and f.last_seq == 11


def test_duplicates_and_late_messages():
    f = StreamFilter()
    got = reasons(f, [cmd(1), cmd(2), cmd(2), cmd(4), cmd(3), cmd(4), cmd(1), cmd(5)])
    assert got == [None, None, "duplicate", None, "out_of_order", "duplicate", "duplicate", None]


def test_replayed_old_messages_are_rejected():
    f = StreamFilter(replay_window=8)
    history = [cmd(s) for s in range(1, 101)]
    assert all(f.check(m) for m in history)
    replay = reasons(f, history)  # the whole history again, identical bytes and stamps
    assert replay[-8:] == ["duplicate"] * 8  # inside the window: known duplicates
    assert set(replay[:-8]) == {"out_of_order"}  # older than the window: merely too old
    assert f.accepted == 100 and f.restarts == 0


def test_stale_by_ticks():
    f = StreamFilter(max_age_ticks=3)
    assert f.check(cmd(1, tick=10), now_tick=13)
    assert f.check(cmd(2, tick=10), now_tick=14).reason == "stale"
    assert f.check(cmd(3, tick=20), now_tick=15)  # from the receiver's future: not stale
    # a stale message still advances the stream: an older one is then out of order
    assert f.check(cmd(5, tick=0), now_tick=30).reason == "stale"
    assert f.check(cmd(4, tick=29), now_tick=30).reason == "out_of_order"
    with pytest.raises(ValueError, match="now_tick"):
        f.check(cmd(6))


def test_stale_by_monotonic_time():
    f = StreamFilter(max_age_ns=2_000_000)
    assert f.check(cmd(1, stamp_ns=10_000_000), now_ns=12_000_000)
    assert f.check(cmd(2, stamp_ns=10_000_001), now_ns=12_000_002).reason == "stale"
    with pytest.raises(ValueError, match="now_ns"):
        f.check(cmd(3, stamp_ns=10_000_002))


def test_expected_sender():
    f = StreamFilter(expected_sender="master-ctl")
    assert f.check(cmd(1, sender="intruder")).reason == "wrong_sender"
    assert f.check(cmd(1, sender="master-ctl"))
    assert f.check(cmd(2, sender="intruder")).reason == "wrong_sender"
    assert f.last_seq == 1  # rejected senders do not touch the stream's state


def test_filter_locks_onto_the_first_sender_until_reset():
    f = StreamFilter()
    assert f.check(cmd(5, sender="a"))
    assert f.check(cmd(6, sender="b")).reason == "wrong_sender"
    f.reset()
    assert f.check(cmd(1, sender="b"))


def test_a_restarted_sender_is_accepted_but_a_replay_is_not():
    f = StreamFilter()
    assert all(f.check(cmd(s)) for s in range(1, 51))  # stamps 1000..50000
    old = cmd(10)
    restarted = cmd(1, stamp_ns=60_000)  # seq starts again, its clock has moved on
    assert f.check(old).reason == "duplicate"
    assert f.check(restarted)
    assert f.restarts == 1 and f.last_seq == 1
    assert f.check(cmd(2, stamp_ns=61_000))
    assert f.check(cmd(30)).reason == "out_of_order"  # first incarnation's stamp 30000: replay
    strict = StreamFilter(accept_restarts=False)
    assert strict.check(cmd(50)) and strict.check(restarted).reason == "out_of_order"


def test_filter_configuration_is_checked():
    for kwargs in ({"max_age_ticks": -1}, {"max_age_ns": -1}, {"replay_window": 0}):
        with pytest.raises(ValueError, match=next(iter(kwargs))):
            StreamFilter(**kwargs)


@settings(deadline=None, max_examples=200)
@given(st.lists(st.integers(1, 40), max_size=80))
def test_only_new_highest_seqs_pass(seqs):
    """Whatever the arrival order, exactly the running maxima are accepted, once each."""
    f = StreamFilter(replay_window=64)
    accepted, highest = [], 0
    for seq in seqs:
        verdict = f.check(cmd(seq))
        if seq > highest:
            assert verdict.accepted
            accepted.append(seq)
            highest = seq
        else:
            assert verdict.reason == ("duplicate" if seq in accepted else "out_of_order")
    assert f.accepted == len(accepted)


# ----------------------------------------------------------------------------- counters


def test_counters_list_every_reason():
    c = RejectionCounters()
    assert c.snapshot() == dict.fromkeys(REASONS, 0)
    assert set(REASONS) == set(DECODE_REASONS) | set(FILTER_REASONS)
    c.add("stale")
    c.add("non_finite", 3)
    snap = c.snapshot()
    assert snap["stale"] == 1 and snap["non_finite"] == 3 and c.total() == 4
    snap["stale"] = 99  # a snapshot is a copy
    assert c["stale"] == 1
    with pytest.raises(ValueError, match="reason"):
        c.add("typo")
    with pytest.raises(ValueError, match="count"):
        c.add("stale", -1)
    c.reset()
    assert c.total() == 0


def test_counters_are_thread_safe():
    c = RejectionCounters()

    def work():
        for _ in range(5000):
            c.add("duplicate")

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert c["duplicate"] == 20000


# ------------------------------------------------------------------------------ receive


def test_receive_decodes_filters_and_counts():
    counters = RejectionCounters()
    f = StreamFilter(expected_type=TorqueCommand, max_age_ticks=5)
    good = encode(cmd(1, tick=10))
    assert receive(good, f, counters, now_tick=10) == cmd(1, tick=10)
    assert receive(good, f, counters, now_tick=10) is None
    assert receive(encode(cmd(2, tick=1)), f, counters, now_tick=10) is None
    assert receive(good[:-1], f, counters, now_tick=10) is None
    assert receive(b"TL\x07\x02" + good[4:], f, counters, now_tick=10) is None
    joint = JointState(sender_id="hw", seq=1, tick=0, stamp_ns=0, q=[0.0], qd=[0.0])
    assert receive(encode(joint), f, counters, now_tick=10) is None
    pose = encode(
        PeerPose(
            sender_id="ctl", seq=9, tick=10, stamp_ns=0, position_m=[0, 0, 0], eps=[0, 0, 0, 1],
            linear_velocity_m_per_s=[0, 0, 0], angular_velocity_rad_per_s=[0, 0, 0],
            state=SafetyState.ENGAGED,
        )
    )  # fmt: skip
    assert receive(pose, f, counters, now_tick=10) is None
    nonzero = {k: v for k, v in counters.snapshot().items() if v}
    assert nonzero == {"duplicate": 1, "stale": 1, "undecodable": 1, "wrong_version": 1,
                       "wrong_type": 2}  # fmt: skip
    assert f.accepted == 1


@settings(deadline=None, max_examples=500)
@given(st.binary(max_size=300))
def test_receive_never_raises_on_garbage(buf):
    counters = RejectionCounters()
    f = StreamFilter(max_age_ticks=10)
    assert receive(buf, f, counters, now_tick=0) is None
    assert counters.total() == 1
