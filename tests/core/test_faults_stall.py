"""The delivery-stall impairment: messages of [start, end) held and released at the end.

Lockstep: the message of tick t is visible with the message of tick ``end`` (``extra_ticks =
end − t``). Realtime: the channel holds each message for ``end − t`` periods after it
arrived, so the whole backlog falls due together, when the message of ``end`` arrives.
"""

from __future__ import annotations

import pytest

from services.faults import channel as channel_module
from services.faults.channel import build_channel, header_tick
from services.faults.counts import expected_injections
from services.faults.plan import StreamPlan
from teleop_config.cell import ConfigError, load_config
from teleop_config.faults.models import Stall
from tests.core.test_faults import STREAM, Collect, config_with, pose_bytes


def test_a_stall_delays_each_message_to_the_interval_end_in_lockstep():
    plan = StreamPlan([Stall(stream=STREAM, start_tick=100, end_tick=130)], STREAM, 1000.0)
    extra = {t: plan.decide(t).extra_ticks(1000.0) for t in range(90, 140)}
    assert all(extra[t] == 0 for t in range(90, 100)), "before: untouched"
    assert all(t + extra[t] == 130 for t in range(100, 130)), "released with tick 130"
    assert all(extra[t] == 0 for t in range(130, 140)), "after: untouched"
    assert all(plan.decide(t).lost is None for t in range(90, 140)), "nothing is lost"


def test_a_stall_in_seconds_at_another_rate():
    plan = StreamPlan([Stall(stream=STREAM, start_s=0.1, end_s=0.13)], STREAM, 500.0)
    assert plan.decide(50).extra_ticks(500.0) == 15 and plan.decide(64).extra_ticks(500.0) == 1
    assert plan.decide(65).extra_ticks(500.0) == 0


def test_the_lockstep_channel_delivers_stalled_poses_with_their_extra_ticks():
    cfg = config_with(Stall(stream=STREAM, start_tick=10, end_tick=40))
    channel, out = build_channel(cfg, STREAM, "slave"), Collect()
    for tick in (9, 10, 25, 39, 40):
        channel(pose_bytes(tick), out)
    assert [(header_tick(p), e) for p, e in out.calls] == [
        (9, 0), (10, 30), (25, 15), (39, 1), (40, 0)]
    counted = expected_injections(cfg.impairments, STREAM, "slave", 1000.0, range(100))
    assert counted["delayed"] == 30 and counted["lost"] == 0


def test_the_realtime_channel_holds_the_backlog_and_releases_it_at_the_end(monkeypatch):
    """Messages arrive on time (tick t at t ms); the stall of [10, 40) holds them and they
    all fall due at 40 ms, in order, none before."""
    now = [0.0]
    monkeypatch.setattr(channel_module.time, "monotonic", lambda: now[0])
    cfg = config_with(Stall(stream=STREAM, start_tick=10, end_tick=40), clock="realtime")
    channel = build_channel(cfg, STREAM, "slave")
    got = []

    def deliver(payload, extra=0):
        got.append((header_tick(payload), round(now[0] * 1000.0, 3), extra))

    for tick in range(50):
        now[0] = tick / 1000.0
        channel.release(deliver)  # the receiving loop's look at its inbox
        channel(pose_bytes(tick), deliver)
    held = [g for g in got if 10 <= g[0] < 40]
    assert [g[0] for g in held] == list(range(10, 40)), "every stalled message, in order"
    assert {g[1] for g in held} == {40.0}, "all released together at the stall's end"
    assert [g[0] for g in got if g[1] < 40.0] == list(range(10)), "nothing of it before"
    assert channel.next_due is None


@pytest.mark.parametrize(("entry", "field"), [
    ({"kind": "stall", "stream": STREAM, "start_tick": 5}, "end_tick or end_s"),
    ({"kind": "stall", "stream": STREAM, "start_tick": 5, "end_tick": 4}, "end_tick"),
])
def test_a_stall_needs_an_end(entry, field):
    with pytest.raises(ConfigError) as err:
        load_config(overrides={"impairments": [entry]}, environ={})
    assert field in str(err.value)
