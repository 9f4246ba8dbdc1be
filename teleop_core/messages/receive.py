"""``receive(buf, filter, counters)``: decode, filter and count in one call.

This is what a subscriber callback calls for every sample: it returns the message if it is
well-formed and wanted, otherwise ``None`` after counting the reason. Malformed bytes never
raise; only misuse of the filter (a staleness check configured without the clock it needs)
raises ``ValueError``, the first time the code runs.
"""

from __future__ import annotations

from teleop_core.messages.codec import decode
from teleop_core.messages.counters import RejectionCounters
from teleop_core.messages.errors import DecodeError
from teleop_core.messages.filter import StreamFilter
from teleop_core.messages.header import MessageBase
from teleop_core.messages.limits import DEFAULT_LIMITS, SanityLimits

__all__ = ["receive"]


def receive(
    buf: bytes | bytearray | memoryview,
    stream_filter: StreamFilter,
    counters: RejectionCounters,
    *,
    now_tick: int | None = None,
    now_ns: int | None = None,
    limits: SanityLimits = DEFAULT_LIMITS,
) -> MessageBase | None:
    """The decoded message if it passes ``stream_filter``, else ``None`` (reason counted)."""
    try:
        msg = decode(buf, stream_filter.expected_type, limits=limits)
    except DecodeError as exc:
        counters.add(exc.reason)
        return None
    verdict = stream_filter.check(msg, now_tick, now_ns)
    if not verdict.accepted:
        counters.add(verdict.reason)
        return None
    return msg
