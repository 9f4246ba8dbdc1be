"""The one-process loop's pose links (services/pose_links.py): a clean stream is a delay
line; an impaired one crosses packed, through the receiver's fault channel, decoded and
counted, and shows the same samples at the same ticks as the delay line where the channel
lets them through."""

from __future__ import annotations

import numpy as np

from services.nodes.samples import PoseSample
from services.pose_links import DelayLine, WireLink, link_of
from services.scenario import Scenario
from teleop_core.control import PoseTwist
from teleop_wire import RejectionCounters, SafetyState


def _config(timeline):
    return Scenario.model_validate({
        "name": "links", "motion": "free_space", "max_ticks": 400, "seed": 3,
        "timeline": timeline, "assert": [{"kind": "all_finite"}],
    }).cell_config()


def _sample(tick: int) -> PoseSample:
    rng = np.random.default_rng(tick)
    eps = rng.normal(size=4)
    pose = PoseTwist(rng.normal(size=3), eps / np.linalg.norm(eps), rng.normal(size=3),
                     rng.normal(size=3))
    return PoseSample(tick, pose, rng.normal(size=6), SafetyState.ENGAGED, tick - 1, 0.5)


def _same(a: PoseSample, b: PoseSample) -> bool:
    return (a.tick == b.tick and a.state == b.state and a.energy_in_j == b.energy_in_j
            and all(np.array_equal(x, y) for x, y in (
                (a.pose.position_m, b.pose.position_m), (a.pose.eps, b.pose.eps),
                (a.pose.linear_m_per_s, b.pose.linear_m_per_s),
                (a.pose.angular_rad_per_s, b.pose.angular_rad_per_s), (a.wrench, b.wrench))))


def _run(link, ticks=range(200)):
    seen = []
    for k in ticks:
        seen.append(link.at(k))
        link.push(_sample(k))
    return seen


def test_a_clean_stream_is_a_delay_line_and_an_impaired_one_a_wire_link():
    counters = RejectionCounters()
    assert isinstance(link_of(_config([]), "master", "slave", counters), DelayLine)
    impaired = _config([{"kind": "loss", "stream": "master/pose", "probability": 0.5}])
    assert isinstance(link_of(impaired, "master", "slave", counters), WireLink)
    assert isinstance(link_of(impaired, "slave", "master", counters), DelayLine)


def test_the_wire_carries_every_sample_bit_for_bit_where_the_channel_lets_it_through():
    config = _config([{"kind": "delay", "stream": "master/pose", "delay_ticks": 3,
                       "start_tick": 50, "end_tick": 100}])
    counters = RejectionCounters()
    wire = _run(link_of(config, "master", "slave", counters))
    line = _run(DelayLine(config.run.delay_ticks))
    assert wire[0] is None and line[0] is None
    for k, (w, d) in enumerate(zip(wire, line, strict=True)):
        if k < 50 or k > 110:  # outside the delayed interval the two see the same sample
            assert (w is None and d is None) or _same(w, d), k
    late = [k for k, (w, d) in enumerate(zip(wire, line, strict=True)) if d is not None
            and (w is None or w.tick != d.tick)]
    assert late and min(late) >= 50 and max(late) <= 104  # delayed by the channel only
    assert sum(counters.snapshot().values()) == 0


def test_corrupted_poses_are_counted_and_never_taken():
    config = _config([{"kind": "corrupt", "stream": "master/pose", "probability": 0.3}])
    counters = RejectionCounters()
    wire = _run(link_of(config, "master", "slave", counters))
    rejected = sum(counters.snapshot().values())
    assert rejected > 20
    taken = {s.tick for s in wire if s is not None}
    assert len(taken) < 200 - rejected + 2  # a corrupted tick is never visible
    for s in wire:
        assert s is None or _same(s, _sample(s.tick))
