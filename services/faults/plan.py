"""The decision for each message of one stream: lost, corrupted, duplicated, how late.

A :class:`StreamPlan` compiles the impairments that apply to one (stream, receiver) into
stages and answers ``decide(tick, size)`` — in lockstep a pure function of (seed, stream,
tick): the same run gives the same decisions, whatever the arrival order or wall time.
Stages, in order: losses (blackout, rate limit, Bernoulli, Gilbert-Elliott; a lost message
skips the rest), corruption (a corrupted message is not also duplicated), duplication,
reordering, delay, jitter, stall. Delays add up in milliseconds and are rounded to whole ticks
once (lockstep) or used as seconds (realtime).

Distributions (``u`` are :func:`~services.faults.rng.uniform` draws):

* loss: lost iff ``u < probability``;
* burst loss: state(start) = good; state(t) flips good→bad iff ``u_t < p``, bad→good iff
  ``u_t < r``; lost iff ``u'_t < loss_bad`` (bad) or ``< loss_good`` (good);
* jitter: uniform ``mean + spread (2u − 1)``, or the inverse-CDF sample of a normal
  N(mean, spread²) truncated to [max(0, mean − 3 spread), mean + 3 spread];
* rate limit (lockstep): with ``m`` allowed messages per tick, the message of tick t
  passes iff ⌊(t − start + 1) m⌋ > ⌊(t − start) m⌋ (an even decimation);
* stall: the message of tick t in [start, end) is delayed by end − t ticks (all of the
  interval are released together, with the message of tick end).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

from services.faults.rng import draw_key, uniform
from teleop_config.faults import models as m

__all__ = ["Decision", "StreamPlan"]


@dataclass(frozen=True)
class Decision:
    lost: str | None = None  # the kind of impairment that dropped the message
    corrupt: bool = False
    copies: int = 0  # extra copies (duplicates)
    delay_ms: float = 0.0

    def extra_ticks(self, rate_hz: float) -> int:
        return round(self.delay_ms * rate_hz / 1000.0)


class _Stage:
    def __init__(self, imp: m.StreamImpairment, index: int, stream: str, rate_hz: float):
        self.imp = imp
        self.rate_hz = rate_hz
        self.start, self.end = imp.interval(rate_hz)
        self.key = draw_key(imp.seed, stream, f"{imp.kind}:{index}")

    def active(self, tick: int) -> bool:
        return tick >= self.start and (self.end is None or tick < self.end)

    def ms(self, ticks: float | None, ms: float | None) -> float:
        return float(ticks) * 1000.0 / self.rate_hz if ticks is not None else float(ms)


class _GilbertElliott:
    """The chain of a :class:`~teleop_config.faults.models.BurstLoss`, computed lazily by tick."""

    def __init__(self, stage: _Stage) -> None:
        self.stage = stage
        self._bad = bytearray()

    def bad(self, tick: int) -> bool:
        s, imp = self.stage, self.stage.imp
        i = tick - s.start
        while len(self._bad) <= i:
            j = len(self._bad)
            if j == 0:
                self._bad.append(0)
                continue
            u = uniform(s.key, s.start + j, 1)
            was_bad = self._bad[j - 1]
            self._bad.append(int(u >= imp.r) if was_bad else int(u < imp.p))
        return bool(self._bad[i])

    def lost(self, tick: int) -> bool:
        imp = self.stage.imp
        threshold = imp.loss_bad if self.bad(tick) else imp.loss_good
        return uniform(self.stage.key, tick, 0) < threshold


class _TokenBucket:
    """Realtime rate limit: ``rate`` tokens per second, at most ``burst`` stored."""

    def __init__(self, rate: float, burst: float) -> None:
        self.rate, self.burst = rate, burst
        self.tokens, self.last = burst, None

    def take(self, now_s: float, cost: float) -> bool:
        if self.last is not None:
            self.tokens = min(self.burst, self.tokens + (now_s - self.last) * self.rate)
        self.last = now_s
        if self.tokens >= cost:
            self.tokens -= cost
            return True
        return False


def _jitter_ms(stage: _Stage, tick: int) -> float:
    imp: m.Jitter = stage.imp
    mean = stage.ms(imp.mean_ticks, imp.mean_ms)
    spread = stage.ms(imp.spread_ticks, imp.spread_ms)
    u = uniform(stage.key, tick, 0)
    if imp.distribution == "uniform":
        return max(0.0, mean + spread * (2.0 * u - 1.0))
    dist = NormalDist(mean, spread)
    lo, hi = dist.cdf(max(0.0, mean - 3.0 * spread)), dist.cdf(mean + 3.0 * spread)
    p = min(max(lo + u * (hi - lo), 1e-12), 1.0 - 1e-12)
    return max(0.0, dist.inv_cdf(p))


class StreamPlan:
    """Decisions for the messages of one stream at one receiver (see the module docstring)."""

    def __init__(self, impairments, stream: str, rate_hz: float, clock: str = "sim") -> None:
        self.stream, self.rate_hz, self.clock = stream, rate_hz, clock
        self.stages = [_Stage(imp, i, stream, rate_hz) for i, imp in enumerate(impairments)]
        self._chains = {id(s): _GilbertElliott(s) for s in self.stages
                        if s.imp.kind == "burst_loss"}
        self._buckets = {}
        for s in self.stages:
            if s.imp.kind == "rate_limit":
                self._buckets[id(s)] = None  # created on first use (needs the size)

    def __bool__(self) -> bool:
        return bool(self.stages)

    def _rate_passes(self, stage: _Stage, tick: int, size: int, now_s: float | None) -> bool:
        imp: m.RateLimit = stage.imp
        per_s = [x for x in (imp.max_messages_per_s,
                             None if imp.max_bytes_per_s is None
                             else imp.max_bytes_per_s / max(size, 1)) if x is not None]
        rate = min(per_s)
        if self.clock == "realtime" and now_s is not None:
            bucket = self._buckets.get(id(stage))
            if bucket is None:
                bucket = self._buckets[id(stage)] = _TokenBucket(rate, imp.burst_messages)
            return bucket.take(now_s, 1.0)
        per_tick = rate / self.rate_hz
        if per_tick >= 1.0:
            return True
        k = tick - stage.start
        return math.floor((k + 1) * per_tick) > math.floor(k * per_tick)

    def _lost(self, stage: _Stage, tick: int, size: int, now_s: float | None) -> bool:
        kind = stage.imp.kind
        if kind == "blackout":
            return True
        if kind == "rate_limit":
            return not self._rate_passes(stage, tick, size, now_s)
        if kind == "loss":
            return uniform(stage.key, tick, 0) < stage.imp.probability
        if kind == "burst_loss":
            return self._chains[id(stage)].lost(tick)
        return False

    def decide(self, tick: int, size: int = 252, now_s: float | None = None) -> Decision:
        """What happens to the message of ``tick`` (``size`` bytes; ``now_s``: realtime)."""
        active = [s for s in self.stages if s.active(tick)]
        for s in active:
            if self._lost(s, tick, size, now_s):
                return Decision(lost=s.imp.kind)
        corrupt, copies, delay = False, 0, 0.0
        for s in active:
            imp, kind = s.imp, s.imp.kind
            if kind == "corrupt" and uniform(s.key, tick, 0) < imp.probability:
                corrupt = True
            elif kind == "duplicate" and uniform(s.key, tick, 0) < imp.probability:
                copies += imp.copies
            elif kind == "reorder" and uniform(s.key, tick, 0) < imp.probability:
                delay += s.ms(imp.by_ticks, imp.by_ms)
            elif kind == "delay":
                delay += s.ms(imp.delay_ticks, imp.delay_ms)
            elif kind == "jitter":
                delay += _jitter_ms(s, tick)
            elif kind == "stall":  # held until the interval's end: released with tick end
                delay += s.ms(s.end - tick, None)
        return Decision(None, corrupt, 0 if corrupt else copies, delay)

    def corrupt_stage(self, tick: int) -> _Stage | None:
        """The first active corruption stage that hit ``tick`` (for its bit positions)."""
        for s in self.stages:
            if (s.imp.kind == "corrupt" and s.active(tick)
                    and uniform(s.key, tick, 0) < s.imp.probability):
                return s
        return None
