"""Counts of rejected messages per reason, shared by every stream filter of a service.

Decode reasons (``errors.DECODE_REASONS``) and filter reasons (``errors.FILTER_REASONS``)
are counted in the same object; ``snapshot()`` always lists every known reason (zeros
included), so dashboards and ``LoopStats.rejected`` see a stable set of keys.

``resyncs`` counts something else: the stream filters' switches to a new track (a restarted
sender, the end of a long outage, a confirmed forged burst; see
:class:`~teleop_core.messages.filter.StreamFilter`). It is no rejection reason, so it is kept
out of ``snapshot()`` and ``total()``.
"""

from __future__ import annotations

import threading

from teleop_core.messages.errors import REASONS

__all__ = ["RejectionCounters"]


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
        """A copy of every reason's count, in ``errors.REASONS`` order."""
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
