"""The sites' shared epoch in realtime (services/procs/site_clock.py) and the pacer on it.

Logic first (the agreement, the first tick of a late joiner, the pacer's catch-up and
skip rules), then a real realtime cell: four processes over Zenoh, whose two hardware
loops must report the same epoch and run every tick of it.
"""

from __future__ import annotations

import time

import pytest

from services.procs.site_clock import ANNOUNCE_S, EpochAgreement, first_tick
from services.procs.timing import Pacer
from teleop_wire import SiteClock
from tests.support.configs import unique_prefix

P = 1_000_000  # 1 ms


def _clock(epoch: int, started: bool, period: int = P) -> SiteClock:
    return SiteClock(sender_id="c/slave-hw", seq=1, tick=0, stamp_ns=1, epoch_unix_ns=epoch,
                     period_ns=period, started=started)


def test_the_later_proposal_wins_on_both_sides():
    a, b = EpochAgreement(P, 5 * P), EpochAgreement(P, 9 * P)
    assert a.epoch() is None  # nothing heard yet
    a.hear(_clock(9 * P, started=False))
    b.hear(_clock(5 * P, started=False))
    assert a.epoch() == b.epoch() == 9 * P


def test_a_running_peer_imposes_its_epoch_even_an_earlier_one():
    late = EpochAgreement(P, 50 * P)  # e.g. a restarted hardware
    late.hear(_clock(3 * P, started=True))
    assert late.epoch() == 3 * P


def test_different_periods_are_refused_naming_the_field():
    agreement = EpochAgreement(P, 0)
    with pytest.raises(ValueError, match=r"run\.rate_hz"):
        agreement.hear(_clock(0, started=False, period=2 * P))


@pytest.mark.parametrize(("now", "expected"), [
    (-5, 0), (0, 0), (1, 1), (P, 1), (P + 1, 2), (1800 * P + 7, 1801)])
def test_a_late_joiner_starts_at_the_next_tick_due(now, expected):
    assert first_tick(0, now, P) == expected


def test_pacer_catches_up_a_few_late_ticks_back_to_back():
    pacer = Pacer(P, start_ns=time.monotonic_ns() - 3 * P)  # three ticks already due
    assert [pacer.wait() for _ in range(3)] == [0, 1, 2]
    assert pacer.skipped == 0


def test_pacer_skips_to_now_after_a_long_stop_and_counts_it():
    pacer = Pacer(P, start_ns=time.monotonic_ns() - 200 * P, first_tick=10)
    tick = pacer.wait()
    assert tick >= 200 and pacer.skipped == tick - 10
    assert pacer.wait() == tick + 1


def test_pacer_starts_at_its_first_tick_on_the_epoch():
    start = time.monotonic_ns() + 2 * P
    pacer = Pacer(P, start_ns=start, first_tick=4)
    assert pacer.wait() == 4
    assert time.monotonic_ns() >= start + 4 * P  # not before its deadline


@pytest.mark.slow
def test_both_realtime_hardware_loops_run_on_one_epoch():
    """Real processes: the two hardware services start at different moments (their
    pybullet worlds take different times to build) and still report the same epoch, run
    every tick from 0 and see every row arrive."""
    from services.orchestrator import run_cell
    from services.procs.control import STAGES as CONTROL_STAGES
    from services.procs.hw import STAGES as HW_STAGES
    from teleop_config.cell import load_config

    config = load_config(overrides={
        "transport.prefix": unique_prefix(), "run.clock": "realtime",
        "run.motion": "free_space", "run.max_ticks": 300,
    })
    run = run_cell(config, timeout_s=120)
    assert run.ok, run.logs
    loops = {name: run.finals[name]["loop"] for name in ("master-hw", "slave-hw")}
    assert loops["master-hw"]["epoch_unix_ns"] == loops["slave-hw"]["epoch_unix_ns"]
    for loop in loops.values():
        assert loop["first_tick"] == 0
        # While agreeing, each announces at 50 Hz (it ping-ponged at the link's RTT rate).
        assert loop["clock_startup_hz"] <= 1.5 / ANNOUNCE_S
        assert loop["ticks"] + loop["skipped_ticks"] == 300
        # Its thread's CPU per stage of a tick (services/procs/hw.py STAGES), all measured.
        assert set(loop["stage_cpu_us"]["p50"]) == set(HW_STAGES)
        assert loop["stage_cpu_us"]["p50"]["physics"] > 0.0
    assert run.rows["master-hw"] == loops["master-hw"]["ticks"]
    for side in ("master", "slave"):
        assert set(run.finals[side]["loop"]["stage_cpu_us"]["p50"]) == set(CONTROL_STAGES)


class _OneClock:
    """A stand-in inbox that yields one SiteClock, then nothing."""

    def __init__(self, msg) -> None:
        self.items = [(0, msg, 0)] if msg is not None else []

    def take(self):
        return self.items.pop() if self.items else None


def test_the_realtime_age_counts_from_the_tick_due_now_on_the_epoch():
    from services.procs.site_clock import RealtimeAge

    now_unix, now_mono = time.time_ns(), time.monotonic_ns()
    epoch = now_unix - 100 * P  # tick 100 is due now
    age = RealtimeAge(_OneClock(_clock(epoch, started=True)), P)
    # this loop is 10 ticks behind its hardware (tick 90) and uses a pose of tick 80:
    assert 20 <= age(90, 80, now_mono) <= 25  # not 10: a late loop sees no fresher pose
    assert age.epoch_ns == epoch
    unannounced = RealtimeAge(_OneClock(None), P)  # no epoch yet: the joint state's tick
    assert unannounced(90, 80, time.monotonic_ns()) == 10
    proposed = RealtimeAge(_OneClock(_clock(epoch - 400 * P, started=False)), P)
    assert proposed(90, 80, time.monotonic_ns()) == 10  # a proposal is not the epoch
    assert proposed.epoch_ns is None
    # silence on this clock: a pose that arrived 50 ticks ago is at least 50 ticks old
    assert unannounced(90, 89, time.monotonic_ns() - 50 * P) >= 50
