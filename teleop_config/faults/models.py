"""The network impairments of one stream, as pydantic models (``kind`` tells them apart).

Each names its ``stream`` (``"master/pose"`` is what the master publishes and the slave
receives; ``"slave/pose"`` the other direction; any ``<side>/<stream>`` works), optionally
the receiving ``receivers`` (default: every subscriber of the stream), an active interval
(:class:`~teleop_config.faults.timing.Timed`) and a ``seed``. Decisions are pure functions of
(seed, stream, message tick): see :mod:`services.faults.plan` for the distributions.
"""

from __future__ import annotations

from typing import Literal

from pydantic import (
    Field,
    NonNegativeFloat,
    PositiveFloat,
    PositiveInt,
    field_validator,
    model_validator,
)

from teleop_config.faults.timing import Timed, one_of
from teleop_config.names import SERVICES

__all__ = [
    "STREAM_KINDS",
    "Blackout",
    "BurstLoss",
    "Corrupt",
    "Delay",
    "Duplicate",
    "Jitter",
    "Loss",
    "RateLimit",
    "Reorder",
    "Stall",
    "StreamImpairment",
]

Probability = Field(ge=0.0, le=1.0)


class StreamImpairment(Timed):
    """What every network impairment has: the stream, its receivers, a seed."""

    stream: str = Field(pattern=r"^(master|slave|operator|system)(/[A-Za-z0-9_\-]+)+$")
    receivers: tuple[str, ...] | None = None
    seed: int = Field(default=0, ge=0, lt=1 << 63)

    @field_validator("receivers")
    @classmethod
    def _known_receivers(cls, value):
        if value is not None:
            unknown = [r for r in value if r not in SERVICES]
            if unknown or not value:
                raise ValueError(f"unknown service(s) {unknown}; known: {list(SERVICES)}")
        return value

    def applies_to(self, stream: str, receiver: str) -> bool:
        return self.stream == stream and (self.receivers is None or receiver in self.receivers)


class Delay(StreamImpairment):
    """A fixed one-way delay added to every message (on top of ``run.delay_ticks``)."""

    kind: Literal["delay"] = "delay"
    delay_ticks: PositiveInt | None = None
    delay_ms: PositiveFloat | None = None

    @model_validator(mode="after")
    def _one(self):
        one_of(self, "delay_ticks", "delay_ms", required=True)
        return self


class Jitter(StreamImpairment):
    """A random delay per message: ``uniform`` on [mean − spread, mean + spread], or
    ``normal`` with σ = spread truncated to [max(0, mean − 3σ), mean + 3σ]."""

    kind: Literal["jitter"] = "jitter"
    distribution: Literal["uniform", "normal"] = "uniform"
    mean_ticks: NonNegativeFloat | None = None
    mean_ms: NonNegativeFloat | None = None
    spread_ticks: PositiveFloat | None = None
    spread_ms: PositiveFloat | None = None

    @model_validator(mode="after")
    def _check(self):
        one_of(self, "mean_ticks", "mean_ms", required=True)
        one_of(self, "spread_ticks", "spread_ms", required=True)
        if self.distribution == "uniform":
            mean = self.mean_ticks if self.mean_ticks is not None else self.mean_ms
            spread = self.spread_ticks if self.spread_ticks is not None else self.spread_ms
            same_unit = (self.mean_ticks is None) == (self.spread_ticks is None)
            if same_unit and spread > mean:
                raise ValueError(f"spread_ticks/spread_ms: a uniform jitter needs spread <= "
                                 f"mean (no negative delay), got {spread} > {mean}")
        return self


class Loss(StreamImpairment):
    """Bernoulli loss: each message is lost with ``probability``, independently."""

    kind: Literal["loss"] = "loss"
    probability: float = Probability


class BurstLoss(StreamImpairment):
    """Gilbert-Elliott loss: a two-state Markov chain stepped once per tick, good → bad
    with ``p``, bad → good with ``r``; a message is lost with ``loss_bad`` in the bad state
    and ``loss_good`` in the good one. Stationary bad fraction p / (p + r), mean burst
    length 1 / r ticks; the chain starts in the good state at the interval's start."""

    kind: Literal["burst_loss"] = "burst_loss"
    p: float = Probability
    r: float = Field(gt=0.0, le=1.0)
    loss_bad: float = Field(default=1.0, ge=0.0, le=1.0)
    loss_good: float = Field(default=0.0, ge=0.0, le=1.0)


class Duplicate(StreamImpairment):
    """With ``probability``, a message is delivered ``1 + copies`` times (same bytes: the
    receiver's filter rejects the copies as ``duplicate``)."""

    kind: Literal["duplicate"] = "duplicate"
    probability: float = Probability
    copies: PositiveInt = 1


class Reorder(StreamImpairment):
    """With ``probability``, a message is held back by ``by_ticks``/``by_ms`` so that the
    following ones overtake it (netem's "reorder"). A receiver keeps only the newest pose,
    so an overtaken one is never used (realtime: counted ``out_of_order``)."""

    kind: Literal["reorder"] = "reorder"
    probability: float = Probability
    by_ticks: PositiveInt | None = None
    by_ms: PositiveFloat | None = None

    @model_validator(mode="after")
    def _one(self):
        one_of(self, "by_ticks", "by_ms", required=True)
        return self


class Corrupt(StreamImpairment):
    """With ``probability``, flip ``bits`` distinct bits of a message. ``positions``:
    ``"framing"`` picks bits the decoder always checks (magic, version, type, reserved
    bytes: every such flip is rejected, so rejection counters equal the injections);
    ``"anywhere"`` picks among all bits (the protocol has no checksum: a flip in a float
    mantissa passes validation and reaches the controller)."""

    kind: Literal["corrupt"] = "corrupt"
    probability: float = Probability
    bits: PositiveInt = Field(default=1, le=32)
    positions: Literal["framing", "anywhere"] = "framing"


class Blackout(StreamImpairment):
    """A partition: every message of the interval is lost. The interval must end."""

    kind: Literal["blackout"] = "blackout"

    @model_validator(mode="after")
    def _bounded(self):
        if self.end_tick is None and self.end_s is None:
            raise ValueError("end_tick or end_s: a blackout needs an end")
        return self


class Stall(StreamImpairment):
    """A delivery stall: every message of ``[start, end)`` is held and all are released
    at the end, as a stalled connection delivers its backlog at once (nothing is lost).
    The message of tick ``t`` is delayed by ``end − t`` ticks: in lockstep it becomes
    visible with the message of tick ``end``; in realtime the channel holds it for
    ``(end − t)`` periods after it arrived, so all fall due when the message of ``end``
    would arrive. The interval must end."""

    kind: Literal["stall"] = "stall"

    @model_validator(mode="after")
    def _bounded(self):
        if self.end_tick is None and self.end_s is None:
            raise ValueError("end_tick or end_s: a stall needs an end")
        return self


class RateLimit(StreamImpairment):
    """A policer: at most ``max_messages_per_s`` messages and/or ``max_bytes_per_s`` bytes
    per second pass; the excess is dropped (not queued). Lockstep: an even decimation by
    tick; realtime: a token bucket of ``burst_messages`` on the wall clock."""

    kind: Literal["rate_limit"] = "rate_limit"
    max_messages_per_s: PositiveFloat | None = None
    max_bytes_per_s: PositiveFloat | None = None
    burst_messages: PositiveInt = 1

    @model_validator(mode="after")
    def _some(self):
        if self.max_messages_per_s is None and self.max_bytes_per_s is None:
            raise ValueError("max_messages_per_s or max_bytes_per_s: give at least one")
        return self


STREAM_KINDS = (Delay, Jitter, Loss, BurstLoss, Duplicate, Reorder, Corrupt, Blackout, Stall,
                RateLimit)
