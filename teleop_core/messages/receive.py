"""``receive(buf, filter, counters)``: decode, filter and count in one call.

This is what a subscriber callback calls for every sample: it returns the message if it is
well-formed and wanted, otherwise ``None`` after counting the reason. Malformed bytes never
raise; only misuse of the filter (a staleness check configured without the clock it needs)
raises ``ValueError``, the first time the code runs. When the filter switches to a new track
(a restarted sender, the end of a long outage, or a confirmed forged burst), the switch is
counted (``counters.resyncs``) and ``on_resync(msg)`` is called, for the caller to log it;
the messages the filter held until then go to ``on_release``.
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
    on_release: Callable[[MessageBase], None] | None = None,
) -> MessageBase | None:
    """The decoded message if it passes ``stream_filter``, else ``None`` (reason counted;
    a message the filter holds for a candidate track is not counted unless dropped).

    When the message confirms a new track, the messages the filter held for it go to
    ``on_release`` first, oldest first (without one they count as ``out_of_order``)."""
    try:
        msg = decode(buf, stream_filter.expected_type, limits=limits)
    except DecodeError as exc:
        counters.add(exc.reason)
        return None
    verdict = stream_filter.check(msg, now_tick, now_ns)
    if verdict.dropped:
        counters.add("out_of_order", verdict.dropped)
    if verdict.resynced:
        counters.add_resync()
        if on_resync is not None:
            on_resync(msg)
    if verdict.released:
        if on_release is None:
            counters.add("out_of_order", len(verdict.released))
        else:
            for held in verdict.released:
                on_release(held)
    if not verdict.accepted:
        if not verdict.held:
            counters.add(verdict.reason)
        return None
    return msg
