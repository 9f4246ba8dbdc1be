"""The low-rate messages: Status, LoopStats and SiteClock (binary header + JSON body on the wire).

These are published a few times a second at most, so their body is a small JSON object
(docs/protocol.md, "JSON-bodied messages"): easy to extend and to read from any language.
Body fields are strict: ints must be JSON integers, floats finite, strings bounded.
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Final

from pydantic import Field, StrictBool, StrictInt, StrictStr

from teleop_core.messages.header import MAX_STAMP_NS, MessageBase
from teleop_core.messages.safety_state import SafetyState

__all__ = ["MAX_COUNTERS", "MAX_TEXT_CHARS", "Counters", "LoopStats", "SiteClock", "Status"]

MAX_TEXT_CHARS: Final = 1024
MAX_COUNTER_NAME_CHARS: Final = 64
MAX_COUNTERS: Final = 256
_MAX_COUNT = 2**63 - 1
#: Largest duration accepted in a LoopStats field (one hour, in µs).
MAX_DURATION_US: Final = 3.6e9

CounterName = Annotated[StrictStr, Field(min_length=1, max_length=MAX_COUNTER_NAME_CHARS)]
Count = Annotated[StrictInt, Field(ge=0, le=_MAX_COUNT)]
#: A name → non-negative count mapping, at most MAX_COUNTERS entries.
Counters = Annotated[dict[CounterName, Count], Field(max_length=MAX_COUNTERS)]
DurationUs = Annotated[float, Field(ge=0.0, le=MAX_DURATION_US, allow_inf_nan=False, strict=True)]


class Status(MessageBase):
    """Any service, low rate: its state, a human-readable line and named counters."""

    TYPE_ID: ClassVar[int] = 4
    BODY_FIELDS: ClassVar[tuple[str, ...]] = ("state", "text", "counters")

    state: SafetyState
    text: Annotated[StrictStr, Field(max_length=MAX_TEXT_CHARS)] = ""
    counters: Counters = Field(default_factory=dict)


class LoopStats(MessageBase):
    """A control loop, low rate: timing of the last window and rejected-message counts.

    ``rejected`` maps a rejection reason (``errors.REASONS``) to its count, as produced by
    ``RejectionCounters.snapshot()``.
    """

    TYPE_ID: ClassVar[int] = 5
    BODY_FIELDS: ClassVar[tuple[str, ...]] = (
        "ticks",
        "period_p50_us",
        "period_p99_us",
        "compute_p50_us",
        "compute_p99_us",
        "deadline_misses",
        "rejected",
    )

    #: Ticks run since the loop started.
    ticks: Count
    period_p50_us: DurationUs
    period_p99_us: DurationUs
    compute_p50_us: DurationUs
    compute_p99_us: DurationUs = 0.0
    deadline_misses: Count = 0
    rejected: Counters = Field(default_factory=dict)


class SiteClock(MessageBase):
    """A realtime hardware loop, a few times a second: the epoch of its tick counter.

    Tick ``k`` of the site runs at ``epoch_unix_ns + k * period_ns`` on the wall clock
    (``CLOCK_REALTIME``, the one clock two machines can share through NTP or PTP). Before
    its loop starts the hardware publishes its *proposal* (``started`` false); once
    started, the epoch it runs on (``started`` true), which a restarted or late peer adopts
    (services/procs/site_clock.py).
    """

    TYPE_ID: ClassVar[int] = 6
    BODY_FIELDS: ClassVar[tuple[str, ...]] = ("epoch_unix_ns", "period_ns", "started")

    epoch_unix_ns: Annotated[StrictInt, Field(ge=0, le=MAX_STAMP_NS)]
    #: The control period; both sites must run the same one.
    period_ns: Annotated[StrictInt, Field(ge=1, le=10**9)]
    started: StrictBool = False
