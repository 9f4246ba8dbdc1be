"""What every timeline entry shares: an optional name, an active interval, durations.

Intervals and durations can be written in ticks or in (milli)seconds, never both:
``start_tick``/``end_tick`` or ``start_s``/``end_s``; ``delay_ticks`` or ``delay_ms``.
Whatever the clock, an interval is evaluated on the **message's tick** (the sender's loop
time: tick / rate_hz seconds since tick 0; in realtime both sites' ticks share one epoch,
services/procs/site_clock.py), so loss, corruption and blackouts fall on the same messages
in both clocks. Durations become ticks in lockstep (``clock = "sim"``)
and wall-clock seconds in ``realtime``: at the default 1 kHz, 1 tick = 1 ms.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, NonNegativeFloat, NonNegativeInt, model_validator

__all__ = ["Timed", "one_of", "to_seconds", "to_ticks"]


def one_of(model: BaseModel, ticks_field: str, ms_field: str, *, required: bool) -> None:
    """Raise naming both fields unless exactly one (or, if not ``required``, at most one)
    of ``ticks_field`` and ``ms_field`` is set."""
    a, b = getattr(model, ticks_field), getattr(model, ms_field)
    if a is not None and b is not None:
        raise ValueError(f"{ticks_field}, {ms_field}: give one of them, not both")
    if required and a is None and b is None:
        raise ValueError(f"{ticks_field} or {ms_field}: one of them is required")


def to_ticks(ticks: float | None, ms: float | None, rate_hz: float) -> int:
    """A duration in whole ticks (milliseconds are rounded to the nearest tick)."""
    if ticks is not None:
        return round(ticks)
    return round((ms or 0.0) * rate_hz / 1000.0)


def to_seconds(ticks: float | None, ms: float | None, rate_hz: float) -> float:
    """A duration in seconds of wall time (ticks are periods of ``rate_hz``)."""
    if ticks is not None:
        return float(ticks) / rate_hz
    return (ms or 0.0) / 1000.0


class Timed(BaseModel):
    """A timeline entry active on the messages of ticks ``[start, end)`` (end: open)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    #: How assertions refer to this entry (``event = "cut"``); default: its ``kind``.
    name: str | None = Field(default=None, min_length=1, max_length=64)
    start_tick: NonNegativeInt | None = None
    end_tick: NonNegativeInt | None = None
    start_s: NonNegativeFloat | None = None
    end_s: NonNegativeFloat | None = None

    @model_validator(mode="after")
    def _check_interval(self):
        one_of(self, "start_tick", "start_s", required=False)
        one_of(self, "end_tick", "end_s", required=False)
        for start, end in (("start_tick", "end_tick"), ("start_s", "end_s")):
            a, b = getattr(self, start), getattr(self, end)
            if a is not None and b is not None and not b > a:
                raise ValueError(f"{end}: must be greater than {start} ({b} <= {a})")
        return self

    def interval(self, rate_hz: float) -> tuple[int, int | None]:
        """``(start, end)`` in ticks; ``end`` is ``None`` for "until the end of the run"."""
        start = to_ticks(self.start_tick, None if self.start_s is None else self.start_s * 1e3,
                         rate_hz)
        end = None
        if self.end_tick is not None or self.end_s is not None:
            end = to_ticks(self.end_tick, None if self.end_s is None else self.end_s * 1e3,
                           rate_hz)
            if end <= start:
                raise ValueError(f"end_tick/end_s: the interval must end after it starts "
                                 f"(start {start}, end {end} ticks)")
        return start, end

    def active(self, tick: int, rate_hz: float) -> bool:
        start, end = self.interval(rate_hz)
        return tick >= start and (end is None or tick < end)

    @property
    def label(self) -> str:
        return self.name or getattr(self, "kind", type(self).__name__)
