"""The low-rate messages: Status, LoopStats, SiteClock, EStop and EStopState.

These are published a few times a second at most, so their body is a small JSON object after
the binary header (docs/protocol.md, "JSON-bodied messages"; encoded by
:mod:`teleop_wire.codec`): easy to extend and to read from any language. Body fields are
strict: ints must be JSON integers, floats finite, strings bounded.

The emergency stop on the wire (docs/protocol.md, "Emergency stop") is the operator's button
and each hardware's latch:

- :class:`EStop` (type 7) on ``<prefix>/<cell>/operator/estop``: a press (``press`` true)
  or a clear of one latch (``press`` false, ``latch`` the id that hardware reported). A
  clear that names another latch, or none, clears nothing: a replayed old clear can never
  release a newer stop.
- :class:`EStopState` (type 8) on ``<prefix>/<cell>/<side>/estop``: what one hardware
  service holds — latched or not, the id of its latch, whether its arm is at rest, and why
  it refused the last clear. Sent a few times a second and at every change; the peer
  hardware reads it to judge "both sides at rest", ``teleop estop`` reads it as the
  acknowledgement.
"""

from __future__ import annotations

import re
from typing import Annotated, ClassVar, Final

from pydantic import Field, StrictBool, StrictInt, StrictStr, field_validator

from teleop_core.safety.states import SafetyState
from teleop_wire.header import MAX_STAMP_NS, MessageBase

__all__ = [
    "LATCH_ID_CHARS",
    "MAX_COUNTERS",
    "MAX_TEXT_CHARS",
    "Counters",
    "EStop",
    "EStopState",
    "LoopStats",
    "SiteClock",
    "Status",
]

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

    ``rejected`` maps a rejection reason (``checks.REASONS``) to its count, as produced by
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


#: A latch id: 16 lower-case hex digits (64 random bits), or "" for none.
LATCH_ID_CHARS: Final = 16
_LATCH = re.compile(r"^(|[0-9a-f]{16})$")
MAX_REASON_CHARS: Final = 256
#: The largest joint speed a report carries (rad/s): more is a sensor fault, not a speed.
MAX_REPORTED_SPEED_RAD_PER_S: Final = 1000.0

Reason = Annotated[StrictStr, Field(max_length=MAX_REASON_CHARS)]


def _latch_id(value: str) -> str:
    if not _LATCH.match(value):
        raise ValueError(f"latch: expected {LATCH_ID_CHARS} lower-case hex digits or '', "
                         f"got {value[:40]!r}")
    return value


class EStop(MessageBase):
    """operator → both hardware services: press the stop, or clear one latch."""

    TYPE_ID: ClassVar[int] = 7
    BODY_FIELDS: ClassVar[tuple[str, ...]] = ("press", "latch", "reason")

    #: True: stop (latch). False: clear the latch named by ``latch``.
    press: StrictBool
    #: The latch a clear releases (a hardware's :attr:`EStopState.latch`); "" for a press.
    latch: StrictStr = ""
    #: Why, in words (logged by the hardware).
    reason: Reason = ""

    @field_validator("latch")
    @classmethod
    def _latch(cls, value: str) -> str:
        return _latch_id(value)


class EStopState(MessageBase):
    """One hardware service → anyone: its e-stop latch and whether its arm is at rest."""

    TYPE_ID: ClassVar[int] = 8
    BODY_FIELDS: ClassVar[tuple[str, ...]] = ("latched", "latch", "at_rest", "speed_rad_per_s",
                                              "refused")

    latched: StrictBool
    #: The id of the current latch ("" when not latched): a clear must name it.
    latch: StrictStr = ""
    #: The arm's largest joint speed is below the rest bound (``run.estop_rest_speed_rad_per_s``).
    at_rest: StrictBool
    #: The arm's largest |q̇| at the last tick (rad/s).
    speed_rad_per_s: float = Field(ge=0.0, le=MAX_REPORTED_SPEED_RAD_PER_S,
                                   allow_inf_nan=False)
    #: Why the last clear was refused ("" if none was, or the last one was accepted).
    refused: Reason = ""

    @field_validator("latch")
    @classmethod
    def _latch(cls, value: str) -> str:
        return _latch_id(value)
