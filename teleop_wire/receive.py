"""``receive(buf, filter, counters)``: decode, filter and count in one call; the counters.

This is what a subscriber callback calls for every sample: it returns the message if it is
well-formed and wanted, otherwise ``None`` after counting the reason. Malformed bytes never
raise; only misuse of the filter (a staleness check configured without the clock it needs)
raises ``ValueError``, the first time the code runs. When the filter switches to a new track
(a restarted sender, the end of a long outage, or a confirmed forged burst), the switch is
counted (``counters.resyncs``) and ``on_resync(msg)`` is called, for the caller to log it;
the messages the filter held until then go to ``on_release``.

:class:`RejectionCounters` counts rejected messages per reason, shared by every stream
filter of a service. Decode reasons (``checks.DECODE_REASONS``) and filter reasons
(``checks.FILTER_REASONS``) are counted in the same object; ``snapshot()`` always lists every
known reason (zeros included), so dashboards and ``LoopStats.rejected`` see a stable set of
keys. ``resyncs`` counts something else: the stream filters' switches to a new track (see
:class:`~teleop_wire.filter.StreamFilter`). It is no rejection reason, so it is kept out of
``snapshot()`` and ``total()``.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from teleop_wire.checks import DEFAULT_LIMITS, REASONS, DecodeError, SanityLimits
from teleop_wire.codec import decode
from teleop_wire.filter import StreamFilter
from teleop_wire.header import MessageBase

__all__ = ["RejectionCounters", "receive"]


class RejectionCounters:
    """Thread-safe per-reason counters (Zenoh callbacks may run on several threads)."""

    __slots__ = ("_counts", "_lock", "_resyncs")

    def __init__(self) -> None:
        self._counts: dict[str, int] = dict.fromkeys(REASONS, 0)
        self._lock = threading.Lock()
        self._resyncs = 0

    def add(self, reason: str, count: int = 1) -> None:
        """Count ``count`` rejections for ``reason``; ``ValueError`` for an unknown reason."""
        if reason not in self._counts:
            raise ValueError(f"reason: unknown rejection reason {reason!r}")
        if count < 0:
            raise ValueError(f"count: must be >= 0, got {count}")
        with self._lock:
            self._counts[reason] += count

    def add_resync(self) -> None:
        """Count one stream filter's switch to a new track."""
        with self._lock:
            self._resyncs += 1

    @property
    def resyncs(self) -> int:
        """Track switches counted so far (all streams of this service)."""
        return self._resyncs

    def __getitem__(self, reason: str) -> int:
        return self._counts[reason]

    def snapshot(self) -> dict[str, int]:
        """A copy of every reason's count, in ``checks.REASONS`` order."""
        with self._lock:
            return dict(self._counts)

    def total(self) -> int:
        """All rejections counted so far."""
        with self._lock:
            return sum(self._counts.values())

    def reset(self) -> None:
        """Set every count (and ``resyncs``) back to zero."""
        with self._lock:
            self._resyncs = 0
            for reason in self._counts:
                self._counts[reason] = 0

    def __repr__(self) -> str:
        nonzero = {k: v for k, v in self.snapshot().items() if v}
        return f"RejectionCounters({nonzero})"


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
    hot: Callable[[object], MessageBase | None] | None = None,
) -> MessageBase | None:
    """The decoded message if it passes ``stream_filter``, else ``None`` (reason counted;
    a message the filter holds for a candidate track is not counted unless dropped).

    When the message confirms a new track, the messages the filter held for it go to
    ``on_release`` first, oldest first (without one they count as ``out_of_order``).

    ``hot`` (optional): a faster decoder of the stream's usual messages, which returns the
    message ``decode`` would, or ``None`` to leave the bytes to ``decode`` (the compiled
    ``teleop_kernels.wire.HotDecoder``, built with the same ``limits``)."""
    msg = None if hot is None else hot(buf)
    if msg is None:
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
            reason = verdict.reason
            assert reason is not None, "a rejected verdict names its reason"
            counters.add(reason)
        return None
    return msg
