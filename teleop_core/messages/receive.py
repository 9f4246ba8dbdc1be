"""``receive(buf, filter, counters)``: decode, filter and count in one call.

This is what a subscriber callback calls for every sample: it returns the message if it is
well-formed and wanted, otherwise ``None`` after counting the reason. Malformed bytes never
raise; only misuse of the filter (a staleness check configured without the clock it needs)
raises ``ValueError``, the first time the code runs. When the filter switches to a new track
(a restarted sender, the end of a long outage, or a confirmed forged burst), the switch is
counted (``counters.resyncs``) and ``on_resync(msg)`` is called, for the caller to log it.
"""

from __future__ import annotations

from collections.abc import Callable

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
    on_resync: Callable[[MessageBase], None] | None = None,
) -> MessageBase | None:
    """The decoded message if it passes ``stream_filter``, else ``None`` (reason counted)."""
    try:
        msg = decode(buf, stream_filter.expected_type, limits=limits)
    except DecodeError as exc:
        counters.add(exc.reason)
        return None
    verdict = stream_filter.check(msg, now_tick, now_ns)
    if verdict.resynced:
        counters.add_resync()
        if on_resync is not None:
            on_resync(msg)
    if not verdict.accepted:
        counters.add(verdict.reason)
        return None
    return msg
