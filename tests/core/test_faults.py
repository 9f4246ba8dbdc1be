"""Fast unit tests of the fault-injection layer: draws, decisions, channels, validation."""

from __future__ import annotations

import random
import signal
import time

import numpy as np
import pytest

from services.faults import process as process_faults
from services.faults.channel import LOST, build_channel, corrupt_payload, framing_bits, header_tick
from services.faults.counts import expected_injections
from services.faults.plan import StreamPlan
from services.faults.rng import draw_key, uniform, uniforms
from services.procs.inbox import Inbox
from teleop_config.cell import ConfigError, load_config
from teleop_config.faults.models import BurstLoss, Corrupt, Duplicate, Jitter, Loss, RateLimit
from teleop_config.faults.process import Kill
from teleop_wire import (
    DecodeError,
    PeerPose,
    RejectionCounters,
    SafetyState,
    decode,
    encode,
)

STREAM = "master/pose"


def pose_bytes(tick: int, seq: int | None = None, stamp_ns: int | None = None) -> bytes:
    seq = tick + 1 if seq is None else seq
    return encode(PeerPose(
        schema_version=2, sender_id="cell0/master", seq=seq, tick=tick,
        stamp_ns=1_000_000 + 1000 * seq if stamp_ns is None else stamp_ns,
        position_m=np.array([0.6, 0.01 * (tick % 7), 0.45]), eps=np.array([0.0, 0.0, 0.0, 1.0]),
        linear_velocity_m_per_s=np.zeros(3), angular_velocity_rad_per_s=np.zeros(3),
        state=SafetyState.ENGAGED,
    ))


def config_with(*impairments, clock: str = "sim"):
    return load_config(overrides={
        "run.clock": clock,
        "impairments": [i.model_dump(mode="json") for i in impairments],
    }, environ={})


class Collect:
    def __init__(self) -> None:
        self.calls: list[tuple[bytes, int]] = []

    def __call__(self, payload: bytes, extra: int = 0) -> None:
        self.calls.append((payload, extra))


# -- draws ------------------------------------------------------------------------------------

def test_scalar_and_vector_draws_agree_bit_for_bit():
    key = draw_key(42, STREAM, "loss:0")
    ticks = np.arange(0, 5000, 7)
    vec = uniforms(key, ticks, 3)
    assert all(vec[i] == uniform(key, int(t), 3) for i, t in enumerate(ticks))
    assert 0.0 <= vec.min() and vec.max() < 1.0
    assert abs(vec.mean() - 0.5) < 0.02


def test_draws_depend_on_seed_stream_salt_and_tick_only():
    a = draw_key(1, STREAM, "loss:0")
    assert a == draw_key(1, STREAM, "loss:0")
    others = {draw_key(2, STREAM, "loss:0"), draw_key(1, "slave/pose", "loss:0"),
              draw_key(1, STREAM, "loss:1")}
    assert a not in others and len(others) == 3
    assert uniform(a, 10) == uniform(a, 10) != uniform(a, 11)


# -- decisions --------------------------------------------------------------------------------

def test_same_seed_same_decisions_whatever_the_order_of_arrival():
    imps = [Loss(stream=STREAM, probability=0.2, seed=9),
            BurstLoss(stream=STREAM, p=0.02, r=0.2, seed=9),
            Jitter(stream=STREAM, mean_ticks=4, spread_ticks=3, seed=9),
            Duplicate(stream=STREAM, probability=0.1, seed=9)]
    ticks = list(range(3000))
    shuffled = ticks.copy()
    random.Random(0).shuffle(shuffled)
    first = StreamPlan(imps, STREAM, 1000.0)
    second = StreamPlan(imps, STREAM, 1000.0)
    in_order = {t: first.decide(t) for t in ticks}
    out_of_order = {t: second.decide(t) for t in shuffled}
    assert in_order == out_of_order
    other_seed = StreamPlan([i.model_copy(update={"seed": 10}) for i in imps], STREAM, 1000.0)
    assert [other_seed.decide(t) for t in ticks] != [in_order[t] for t in ticks]


def test_bernoulli_loss_rate():
    plan = StreamPlan([Loss(stream=STREAM, probability=0.3, seed=1)], STREAM, 1000.0)
    lost = np.array([plan.decide(t).lost is not None for t in range(20000)])
    assert abs(lost.mean() - 0.3) < 4 * np.sqrt(0.3 * 0.7 / lost.size)


def _runs(mask: np.ndarray) -> np.ndarray:
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return np.nonzero(edges == -1)[0] - np.nonzero(edges == 1)[0]


@pytest.mark.slow
def test_gilbert_elliott_bursts_have_the_stationary_fraction_and_mean_length():
    p, r = 0.01, 0.1
    plan = StreamPlan([BurstLoss(stream=STREAM, p=p, r=r, seed=3)], STREAM, 1000.0)
    n = 200_000
    lost = np.array([plan.decide(t).lost is not None for t in range(n)])
    assert abs(lost.mean() - p / (p + r)) < 0.01          # 0.0909
    bursts = _runs(lost)
    assert abs(bursts.mean() - 1.0 / r) < 0.8             # geometric, mean 10 ticks
    assert bursts.max() > 30, "bursts, not isolated losses"
    bernoulli = StreamPlan([Loss(stream=STREAM, probability=p / (p + r), seed=3)], STREAM,
                           1000.0)
    iid = np.array([bernoulli.decide(t).lost is not None for t in range(n)])
    assert _runs(iid).mean() < 1.2


def test_gilbert_elliott_loss_in_each_state():
    plan = StreamPlan([BurstLoss(stream=STREAM, p=0.05, r=0.05, loss_bad=0.5, loss_good=0.1,
                                 seed=4)], STREAM, 1000.0)
    lost = np.array([plan.decide(t).lost is not None for t in range(100_000)])
    assert abs(lost.mean() - 0.3) < 0.02  # half the time in each state: (0.5 + 0.1) / 2


@pytest.mark.parametrize("distribution", ["uniform", "normal"])
def test_jitter_distributions(distribution):
    imp = Jitter(stream=STREAM, distribution=distribution, mean_ms=10.0, spread_ms=3.0, seed=2)
    plan = StreamPlan([imp], STREAM, 1000.0, clock="realtime")
    ms = np.array([plan.decide(t).delay_ms for t in range(20000)])
    if distribution == "uniform":
        assert ms.min() >= 7.0 and ms.max() <= 13.0
        assert abs(ms.std() - 3.0 / np.sqrt(3.0)) < 0.05
    else:
        assert ms.min() >= 1.0 and ms.max() <= 19.0      # truncated at ±3σ
        assert abs(ms.std() - 3.0 * 0.9866) < 0.08         # σ of the ±3σ truncated normal
    assert abs(ms.mean() - 10.0) < 0.1
    ticks = {plan.decide(t).extra_ticks(1000.0) for t in range(2000)}
    assert ticks <= set(range(0, 20)) and len(ticks) > 5


def test_rate_limit_is_an_even_decimation_in_lockstep():
    plan = StreamPlan([RateLimit(stream=STREAM, max_messages_per_s=250)], STREAM, 1000.0)
    passed = [t for t in range(1000) if plan.decide(t).lost is None]
    assert len(passed) == 250 and set(np.diff(passed)) == {4}
    by_bytes = StreamPlan([RateLimit(stream=STREAM, max_bytes_per_s=60_000)], STREAM, 1000.0)
    assert sum(by_bytes.decide(t, 240).lost is None for t in range(1000)) == 250


def test_intervals_bound_the_impairment():
    plan = StreamPlan([Loss(stream=STREAM, probability=1.0, start_tick=100, end_s=0.2)],
                      STREAM, 1000.0)
    lost = [t for t in range(400) if plan.decide(t).lost]
    assert lost == list(range(100, 200))


# -- channels ---------------------------------------------------------------------------------

def test_no_channel_without_matching_impairments():
    cfg = config_with(Loss(stream=STREAM, probability=0.5, receivers=("slave",)))
    assert build_channel(cfg, STREAM, "master") is None
    assert build_channel(cfg, "slave/pose", "slave") is None
    assert build_channel(cfg, STREAM, "slave") is not None
    assert build_channel(load_config(environ={}), STREAM, "slave") is None


def test_lockstep_loss_is_a_tombstone_on_pose_streams_and_nothing_elsewhere():
    cfg = config_with(Loss(stream=STREAM, probability=1.0),
                      Loss(stream="master/hw/joint_state", probability=1.0))
    out = Collect()
    build_channel(cfg, STREAM, "slave")(pose_bytes(5), out)
    assert out.calls == [(pose_bytes(5), LOST)]
    out = Collect()
    build_channel(cfg, "master/hw/joint_state", "master")(pose_bytes(5), out)
    assert out.calls == []


def test_each_tick_is_impaired_once_and_resent_copies_pass_plainly():
    cfg = config_with(Duplicate(stream=STREAM, probability=1.0, copies=2))
    channel, out = build_channel(cfg, STREAM, "slave"), Collect()
    channel(pose_bytes(7, seq=8), out)
    channel(pose_bytes(7, seq=9), out)  # a lockstep re-send: same tick, fresh seq
    assert [p for p, _ in out.calls] == [pose_bytes(7, seq=8)] * 3 + [pose_bytes(7, seq=9)]


def test_duplicates_and_corruptions_are_counted_by_the_receiver_exactly():
    imps = (Duplicate(stream=STREAM, probability=0.1, seed=5),
            Corrupt(stream=STREAM, probability=0.05, bits=2, seed=6))
    cfg = config_with(*imps)
    counters = RejectionCounters()
    inbox = Inbox(PeerPose, counters, fifo=True, expected_sender="cell0/master",
                  channel=build_channel(cfg, STREAM, "slave"))
    for tick in range(2000):
        inbox(pose_bytes(tick))
        inbox.box.drain()
    expected = expected_injections(cfg.impairments, STREAM, "slave", 1000.0, range(2000))
    counts = counters.snapshot()
    assert expected["duplicate"] > 100 and expected["corrupt"] > 50
    assert counts["duplicate"] == expected["duplicate"]
    decode_reasons = counts["undecodable"] + counts["wrong_version"] + counts["wrong_type"]
    assert decode_reasons == expected["corrupt"]


def test_framing_and_anywhere_flips_are_always_rejected():
    key = draw_key(0, STREAM, "corrupt:0")
    payload = pose_bytes(3)
    assert header_tick(payload) == 3 and len(framing_bits(payload)) == 8 * 13
    for tick in range(300):
        bad = corrupt_payload(payload, key, tick, 1 + tick % 4, "framing")
        assert bad != payload
        with pytest.raises(DecodeError):
            decode(bad, PeerPose)
    accepted = 0
    for tick in range(300):
        try:
            decode(corrupt_payload(payload, key, tick, 1, "anywhere"), PeerPose)
            accepted += 1
        except DecodeError:
            pass
    assert accepted == 0, "the CRC-32 trailer rejects every single-bit flip, anywhere"


def test_realtime_channel_holds_delayed_messages_until_due_and_drops_lost_ones():
    cfg = config_with(Jitter(stream=STREAM, mean_ms=30.0, spread_ms=1.0),
                      Loss(stream=STREAM, probability=1.0, start_tick=10), clock="realtime")
    channel = build_channel(cfg, STREAM, "slave")
    calls = []

    def deliver(payload, extra=0):
        calls.append((header_tick(payload), extra))

    channel(pose_bytes(12), deliver)  # lost
    channel(pose_bytes(1), deliver)   # due in ~30 ms
    channel.release(deliver)
    due = channel.next_due
    assert calls == [] and due is not None and due - time.monotonic() > 0.02  # ~30 ms ahead
    channel.release(deliver, now=due - 1e-3)  # a look at the inbox just before: still held
    assert calls == []
    channel.release(deliver, now=due)  # the receiving loop's first look once it is due
    assert calls == [(1, 0)] and channel.next_due is None


def test_process_fault_fires_once_and_not_in_a_restarted_process(monkeypatch):
    sent = []
    monkeypatch.setattr(process_faults, "GRACE_S", 0.0)
    monkeypatch.setattr(process_faults.os, "kill", lambda pid, sig: sent.append(sig))
    entries = [Kill(service="master", at_tick=100)]
    trigger = process_faults.trigger_for(entries, "master/hw/joint_state", "master", 1000.0)
    assert process_faults.trigger_for(entries, "slave/pose", "master", 1000.0) is None
    for tick in (98, 99, 100, 101):
        trigger.check(tick)
    assert sent == [signal.SIGKILL]
    restarted = process_faults.trigger_for(entries, "master/hw/joint_state", "master", 1000.0)
    restarted.check(700)
    assert sent == [signal.SIGKILL]


# -- validation -------------------------------------------------------------------------------

@pytest.mark.parametrize(("entry", "field"), [
    ({"kind": "loss", "stream": STREAM, "probability": 1.5}, "impairments.0.loss.probability"),
    ({"kind": "delay", "stream": STREAM, "delay_ms": 3.0, "delay_ticks": 3}, "delay_ticks"),
    ({"kind": "delay", "stream": STREAM}, "delay_ticks or delay_ms"),
    ({"kind": "jitter", "stream": STREAM, "mean_ticks": 2, "spread_ticks": 3}, "spread_ticks"),
    ({"kind": "blackout", "stream": STREAM, "start_tick": 5}, "end_tick or end_s"),
    ({"kind": "blackout", "stream": STREAM, "start_tick": 5, "end_tick": 5}, "end_tick"),
    ({"kind": "loss", "stream": "nowhere", "probability": 0.1}, "impairments.0.loss.stream"),
    ({"kind": "loss", "stream": STREAM, "probability": 0.1, "receivers": ["robot"]},
     "impairments.0.loss.receivers"),
    ({"kind": "burst_loss", "stream": STREAM, "p": 0.1, "r": 0.0}, "impairments.0.burst_loss.r"),
    ({"kind": "rate_limit", "stream": STREAM}, "max_messages_per_s or max_bytes_per_s"),
    ({"kind": "freeze", "service": "slave", "at_tick": 5}, "impairments.0.freeze.duration_s"),
    ({"kind": "kill", "service": "robot", "at_tick": 5}, "impairments.0.kill.service"),
    ({"kind": "kill", "service": "slave"}, "at_tick or at_s"),
    ({"kind": "loss", "stream": STREAM, "probability": 0.1, "typo": 1}, "loss.typo"),
    ({"kind": "lose", "stream": STREAM}, "impairments.0"),
])
def test_validation_errors_name_the_field(entry, field):
    with pytest.raises(ConfigError) as err:
        load_config(overrides={"impairments": [entry]}, environ={})
    assert field in str(err.value)
