"""Receive-side filtering: duplicates, reordering, replays, staleness, senders, counting."""

from __future__ import annotations

import threading

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from teleop_wire import (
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


MS = 1_000_000
T0 = 10**12  # an arbitrary monotonic clock reading, ns


def live(seq: int, stamp_ns: int | None = None, sender: str = "ctl", tick: int | None = None):
    """A message of a 1 kHz sender: stamps 1 ms apart."""
    tick = (seq if seq < 2**62 else 0) if tick is None else tick
    return cmd(seq, tick=tick, stamp_ns=T0 + MS * seq if stamp_ns is None else stamp_ns,
               sender=sender)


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
    history = [live(s) for s in range(1, 1001)]  # one second at 1 kHz
    assert all(f.check(m) for m in history)
    replay = reasons(f, history[:400] + history[-8:])  # older than MAX_STAMP_GAP_NS; newest 8
    assert set(replay[:400]) == {"out_of_order"}  # a replay older than the stamp gap
    assert replay[-8:] == ["duplicate"] * 8  # inside the window: known duplicates
    assert f.accepted == 1000 and f.resyncs == 0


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


def test_a_restarted_sender_is_confirmed_but_a_replay_is_not():
    f = StreamFilter()
    assert all(f.check(cmd(s)) for s in range(1, 51))  # stamps 1000..50000
    assert f.check(cmd(10)).reason == "duplicate"
    # seq starts again, its clock has moved on: taken over by its CONFIRM_MESSAGES-th message
    restarted = [cmd(s, stamp_ns=60_000 + 1000 * s) for s in range(1, 8)]
    got = [f.check(m) for m in restarted]
    assert [v.accepted for v in got] == [False] * 4 + [True] * 3
    assert [v.resynced for v in got] == [False] * 4 + [True, False, False]
    assert got[0].reason == "out_of_order"
    assert f.resyncs == f.restarts == 1 and f.last_seq == 7
    assert f.check(cmd(30)).reason == "duplicate"  # first incarnation's copy, still in the ring
    assert f.check(cmd(30, stamp_ns=30_500)).reason == "out_of_order"  # older stamp
    strict = StreamFilter(accept_restarts=False)
    assert strict.check(cmd(50))
    assert set(reasons(strict, restarted)) == {"out_of_order"}


def test_filter_configuration_is_checked():
    for kwargs in ({"max_age_ticks": -1}, {"max_age_ns": -1}, {"replay_window": 0},
                   {"max_seq_gap": 0}, {"max_stamp_gap_ns": -1}, {"confirm_messages": 0}):
        with pytest.raises(ValueError, match=next(iter(kwargs))):
            StreamFilter(**kwargs)


@settings(deadline=None, max_examples=200)
@given(st.lists(st.integers(1, 40), max_size=80))
def test_only_new_highest_seqs_pass(seqs):
    """Whatever the arrival order, exactly the running maxima are accepted, once each (with
    no confirmation of candidates: see the next test for rows of late messages)."""
    f = StreamFilter(replay_window=64, confirm_messages=10**9)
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


def test_a_row_of_confirm_messages_late_messages_is_a_resync():
    """A message that overtook confirm_messages others (stamps within MAX_STAMP_GAP_NS): the
    late row is indistinguishable from the live stream coming back after a forged message
    that looked continuous, so the filter switches to it; the stream then goes on."""
    f = StreamFilter()
    assert all(f.check(live(s)) for s in range(1, 11))
    assert f.check(live(16))
    got = [f.check(live(s)).accepted for s in range(11, 16)]
    assert got == [False] * 4 + [True] and f.resyncs == 1
    assert f.check(live(16)).reason == "duplicate"  # the ring still knows it
    assert f.check(live(17)) and f.resyncs == 1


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


# ----------------------------------------------------- continuity and confirmation (forgeries)

CONFIRM = 5
LAST = 1000  # the live stream's last seq before a forgery; its stamp is T0 + LAST ms
LAST_NS = T0 + MS * LAST
MIN = 60 * 1000 * MS

#: The forged single messages of "Hostile input, round two": (seq, stamp_ns).
FORGERIES = {
    "stamp +1 s, seq 1": (1, LAST_NS + 1000 * MS),
    "stamp +1 min, seq 1": (1, LAST_NS + MIN),
    "stamp +50 min, seq 1": (1, LAST_NS + 50 * MIN),
    "stamp +1 s, seq last+1": (LAST + 1, LAST_NS + 1000 * MS),
    "stamp +1 min, seq last+1": (LAST + 1, LAST_NS + MIN),
    "stamp +50 min, seq last+1": (LAST + 1, LAST_NS + 50 * MIN),
    "seq 2**63": (2**63, LAST_NS + MS // 2),
    "seq last+10**6": (LAST + 10**6, LAST_NS + MS // 2),
    "seq reset, current stamp": (1, LAST_NS + MS // 2),
    "seq reset, older stamp": (1, LAST_NS - 100 * MS),
    "seq reset, much older stamp": (1, LAST_NS - 10 * MIN),
}


def live_filter(**kwargs) -> StreamFilter:
    f = StreamFilter(**kwargs)
    assert all(f.check(live(s)) for s in range(1, LAST + 1))
    return f


def state(f: StreamFilter):
    return f.last_seq, f.last_stamp_ns, list(f._ring), f.sender_id, f.accepted, f.resyncs


@pytest.mark.parametrize("kind", sorted(FORGERIES))
def test_a_single_forged_message_is_rejected_and_changes_nothing(kind):
    """The case of the issue: seq 1 and a stamp 50 min ahead cut the stream for good."""
    f = live_filter()
    seq, stamp = FORGERIES[kind]
    before = state(f)
    verdict = f.check(live(seq, stamp))
    assert not verdict and verdict.reason in {"out_of_order", "duplicate"}
    assert state(f) == before, "a rejected message never updates the current track"
    assert all(f.check(live(s)) for s in range(LAST + 1, LAST + 100))
    assert f.resyncs == 0 and f.candidate is None


@pytest.mark.parametrize("kind", sorted(FORGERIES))
def test_a_forged_burst_shorter_than_the_confirmation_changes_nothing(kind):
    f = live_filter()
    seq, stamp = FORGERIES[kind]
    forged = [live(seq + i, stamp + i * MS) for i in range(f.confirm_messages - 1)]
    # in a row, then interleaved with the live stream
    assert not any(f.check(m) for m in forged)
    s = LAST + 1
    for m in forged:
        assert f.check(live(s)) and not f.check(m)
        s += 1
    assert all(f.check(live(n)) for n in range(s, s + 50))
    assert f.resyncs == 0


@pytest.mark.parametrize("burst", [CONFIRM, 20, 200])
@pytest.mark.parametrize("kind", sorted(FORGERIES))
def test_a_confirmed_forged_burst_is_taken_back_by_the_live_stream(kind, burst):
    """A burst of confirm_messages forged messages between two live ones wins the stream; the
    live sender takes it back with its confirm_messages-th message (no permanent cut)."""
    f = live_filter()
    seq, stamp = FORGERIES[kind]
    if stamp < LAST_NS - f.max_stamp_gap_ns:
        pytest.skip("too old to start a candidate at all")
    forged = [live(seq + i, stamp + i * MS) for i in range(burst)]
    got = [f.check(m).accepted for m in forged]
    assert got == [False] * (f.confirm_messages - 1) + [True] * (burst - f.confirm_messages + 1)
    after = [f.check(live(s)) for s in range(LAST + 1, LAST + 41)]
    rejected = [not v for v in after]
    assert sum(rejected) <= f.confirm_messages - 1 and all(after[f.confirm_messages - 1:])
    assert f.resyncs in (1, 2) and f.last_seq == LAST + 40  # 1: continuous with the forgery


def test_the_gap_bounds_and_the_confirmation_are_what_the_protocol_says():
    from teleop_wire.filter import CONFIRM_MESSAGES, MAX_SEQ_GAP, MAX_STAMP_GAP_NS

    assert (MAX_SEQ_GAP, MAX_STAMP_GAP_NS, CONFIRM_MESSAGES) == (5000, 500_000_000, 5)
    f = live_filter()
    assert f.check(live(LAST + 5000, LAST_NS + 500 * MS))  # both bounds inclusive
    f = live_filter()
    assert not f.check(live(LAST + 5001, LAST_NS + 500 * MS))
    f = live_filter()
    assert not f.check(live(LAST + 1, LAST_NS + 500 * MS + 1))
    f = live_filter()
    assert f.check(live(LAST + 1, LAST_NS))  # the same stamp: continuous
    assert not live_filter().check(live(LAST + 1, LAST_NS - 1))  # newer seq, older stamp


def test_a_restarted_sender_is_taken_over_after_confirm_messages():
    f = live_filter()
    for gap_ms in (300, 10_000, 50 * 60 * 1000):  # restarted at once, after 10 s, after 50 min
        base = f.last_stamp_ns + gap_ms * MS
        got = [f.check(live(s, base + s * MS)) for s in range(1, 30)]
        assert [v.accepted for v in got] == [False] * 4 + [True] * 25
        assert [v.resynced for v in got].count(True) == 1
    assert f.resyncs == 3
    assert f.check(live(LAST, LAST_NS)).reason == "duplicate"  # the old incarnation's copy
    assert f.check(live(LAST - 1, LAST_NS)).reason == "out_of_order"  # old, no copy


def test_a_restart_survives_one_forged_message_in_its_confirmation():
    f = live_filter()
    base = LAST_NS + 300 * MS
    msgs = [live(s, base + s * MS) for s in range(1, 30)]
    msgs.insert(2, live(2**63, base + MIN))
    got = [f.check(m).accepted for m in msgs]
    assert got.index(True) <= 2 * f.confirm_messages  # well inside the 20-tick watchdog
    assert all(got[got.index(True):]) and f.resyncs == 1


def test_ordinary_loss_reordering_duplicates_and_resends_stay_continuous():
    f = StreamFilter()
    s, t = 0, T0
    accepted = 0
    for i in range(3000):
        s += 1
        t += 50 * MS if i % 100 == 0 else MS  # a lockstep re-send every now and then
        if i % 7 == 3 or 1000 <= i < 1300:  # scattered loss; 300 lost in a row
            continue
        assert f.check(live(s, t)), (i, s)
        accepted += 1
    assert f.resyncs == 0 and f.accepted == accepted
    # reordering within the window: the late one is out_of_order, the stream goes on
    assert f.check(live(s + 2, t + 2 * MS))
    assert f.check(live(s + 1, t + MS)).reason == "out_of_order"
    assert f.check(live(s + 2, t + 2 * MS)).reason == "duplicate"
    assert f.check(live(s + 3, t + 3 * MS)) and f.resyncs == 0


def test_lockstep_resends_every_50_ms_stay_continuous():
    f = StreamFilter()
    assert all(f.check(live(s, T0 + 50 * MS * s)) for s in range(1, 200))
    t = f.last_stamp_ns
    assert all(f.check(live(s, t + 100 * MS * (s - 199))) for s in range(200, 300))  # clock
    assert f.resyncs == 0


def test_a_two_second_outage_is_resynchronised_after_confirm_messages():
    f = live_filter()
    for first in (LAST + 2000, LAST + 1):  # the sender went on (all lost) / it was paused
        base = f.last_stamp_ns + 2000 * MS
        got = [f.check(live(first + i, base + i * MS)).accepted for i in range(20)]
        assert got == [False] * 4 + [True] * 16
        assert f.last_seq == first + 19
    assert f.resyncs == 2


def test_candidate_messages_never_touch_the_current_track():
    f = live_filter()
    before = state(f)
    for i in range(f.confirm_messages - 1):
        assert f.check(live(1 + i, LAST_NS + MIN + i * MS)).reason == "out_of_order"
        assert state(f) == before
    assert f.candidate == (4, LAST_NS + MIN + 3 * MS, 4)
    assert f.check(live(LAST + 1)) and f.candidate is None  # the live stream drops it
    f.reset()
    assert f.candidate is None and f.last_seq == 0 and f.check(live(7, T0))


def test_a_confirmed_track_releases_its_held_messages_in_order():
    """A lockstep receiver needs every tick: the switch loses none of the candidate's."""
    f = live_filter()
    restarted = [live(1 + i, LAST_NS + MIN + i * MS) for i in range(f.confirm_messages)]
    verdicts = [f.check(m) for m in restarted]
    assert [v.held for v in verdicts[:-1]] == [True] * 4
    assert all(v.reason == "out_of_order" and not v.accepted for v in verdicts[:-1])
    last = verdicts[-1]
    assert last.accepted and last.resynced and not last.held
    assert [m.seq for m in last.released] == [1, 2, 3, 4]
    assert f.accepted == LAST + 5
    for m in restarted:  # every one of them is in the replay window now
        assert f.check(m).reason == "duplicate"


def test_a_dropped_candidate_reports_its_held_messages_once():
    f = live_filter()
    held = [f.check(live(1 + i, LAST_NS + MIN + i * MS)) for i in range(3)]
    assert all(v.held and v.dropped == 0 for v in held)
    back = f.check(live(LAST + 1))  # the live stream goes on: the candidate is given up
    assert back.accepted and back.dropped == 3 and f.candidate is None
    assert f.check(live(LAST + 2)).dropped == 0
    # a candidate replaced by another discontinuous message: the first one's held go
    assert f.check(live(1, LAST_NS + MIN)).held
    other = f.check(live(1, LAST_NS + 2 * MIN))
    assert other.held and other.dropped == 1


def test_held_messages_too_old_by_then_are_not_released():
    f = StreamFilter(max_age_ticks=2)
    assert all(f.check(live(s), now_tick=s) for s in range(1, LAST + 1))
    restarted = [live(1 + i, LAST_NS + MIN + i * MS, tick=LAST + 1 + i) for i in range(5)]
    verdicts = [f.check(m, now_tick=LAST + 5) for m in restarted]
    assert verdicts[-1].resynced and [m.tick for m in verdicts[-1].released] == [
        LAST + 3, LAST + 4]


def test_receive_delivers_released_messages_and_counts_only_dropped_ones():
    counters, got = RejectionCounters(), []
    f = StreamFilter(expected_type=TorqueCommand)
    for s in range(1, 10):
        got.append(receive(encode(live(s)), f, counters, on_release=got.append))
    for s in range(1, 6):  # a restarted sender
        got.append(receive(encode(live(s, T0 + MIN + s * MS)), f, counters,
                           on_release=got.append))
    seqs = [None if m is None else m.seq for m in got]
    assert seqs == list(range(1, 10)) + [None] * 4 + [1, 2, 3, 4, 5]
    assert counters.total() == 0 and counters.resyncs == 1
    for s in range(1, 3):  # a burst too short to be confirmed, then the sender again
        receive(encode(live(s, T0 + 2 * MIN + s * MS)), f, counters, on_release=got.append)
    assert receive(encode(live(6, T0 + MIN + 6 * MS)), f, counters) is not None
    assert counters["out_of_order"] == 2 and counters.total() == 2


def test_receive_counts_and_reports_resyncs():
    counters, seen = RejectionCounters(), []
    f = StreamFilter(expected_type=TorqueCommand)
    for s in range(1, 10):
        assert receive(encode(live(s)), f, counters, on_resync=seen.append) is not None
    for s in range(1, 6):
        receive(encode(live(s, T0 + MIN + s * MS)), f, counters, on_resync=seen.append)
    assert counters.resyncs == 1 and f.resyncs == 1 and [m.seq for m in seen] == [5]
    assert counters["out_of_order"] == 4 and "resyncs" not in counters.snapshot()
    counters.reset()
    assert counters.resyncs == 0


_U64 = 2**64 - 1


@settings(deadline=None, max_examples=1500)
@given(
    at=st.integers(1, 60),
    dseq=st.one_of(st.integers(-2000, 10_000), st.integers(-(2**40), 2**63)),
    dstamp=st.one_of(st.integers(-2 * 10**9, 2 * 10**9), st.integers(-(2**60), 2**62)),
    lost=st.sets(st.integers(0, 120), max_size=30),
    clock=st.booleans(),
)
@pytest.mark.slow
def test_one_forged_message_in_a_live_stream(at, dseq, dstamp, lost, clock):
    """Any single forged message interleaved into a live stream (with loss): it is accepted
    only if it is continuous with the live stream (indistinguishable from the sender) and then
    the live stream is never rejected for more than confirm_messages - 1 messages in a row;
    otherwise it is rejected and the live stream is never rejected at all."""
    f = StreamFilter()
    stream = [live(s) for s in range(1, 121) if s not in lost]
    forged_accepted, run, worst = None, 0, 0
    for i, m in enumerate(stream):
        if i == at:
            seq = min(max(f.last_seq + dseq, 1), _U64)
            stamp = min(max(f.last_stamp_ns + dstamp, 0), _U64)
            continuous = (f.last_stamp_ns >= 0 and 0 < seq - f.last_seq <= f.max_seq_gap
                          and 0 <= stamp - f.last_stamp_ns <= f.max_stamp_gap_ns)
            # with the receiver's clock: the forgery arrives right after the last live message
            rx = {"now_ns": f._last_rx_ns + 1000} if clock else {}
            forged_accepted = f.check(live(seq, stamp), **rx).accepted
            if forged_accepted:
                assert continuous
        rx = {"now_ns": m.stamp_ns + 200_000} if clock else {}  # received 0.2 ms after sent
        if f.check(m, **rx).accepted:
            run = 0
        else:
            run += 1
            worst = max(worst, run)
    if forged_accepted:
        assert worst <= f.confirm_messages - 1
    else:
        assert worst == 0


def test_the_receivers_clock_keeps_a_paused_sender_continuous():
    """Given now_ns, the stamp bound widens by the receiver's own time since the track's last
    message: a sender starved for 2 s stays continuous, a stamp 1 s ahead arriving 1 ms after
    the last message does not."""
    f = StreamFilter()
    for s in range(1, 101):
        assert f.check(live(s), now_ns=live(s).stamp_ns + 10**5)
    late = T0 + MS * 100 + 2000 * MS
    assert f.check(live(101, late), now_ns=late + 10**5) and f.resyncs == 0
    forged = live(102, late + 1000 * MS)
    assert f.check(forged, now_ns=late + 10**5 + MS).reason == "out_of_order"
    assert f.check(live(102, late + MS), now_ns=late + 2 * MS) and f.resyncs == 0
    # without now_ns: the fixed bound only
    g = StreamFilter()
    assert g.check(live(100)) and not g.check(live(101, late))
