"""Mailboxes: where Zenoh callbacks drop received samples, so they never block its thread.

A Zenoh subscriber callback must return quickly (it runs on a thread that delivers every
sample of the subscription). A mailbox's ``put`` only takes a lock, stores the item and wakes
waiters; the control loop (or a test) takes items on its own thread and can ``wait(timeout)``
for a new one instead of sleeping.

- :class:`LatestMailbox`: keeps only the newest item (a control loop wants the latest peer
  pose, not a backlog). An item overwritten before it was taken counts as ``overwritten``.
- :class:`FifoMailbox`: a bounded FIFO; when full, ``put`` drops the *oldest* item and counts
  it in ``dropped`` (lockstep consumers want every tick, but must not grow without bound).
"""

from __future__ import annotations

import threading
from collections import deque
from typing import Generic, TypeVar

__all__ = ["FifoMailbox", "LatestMailbox", "Mailbox"]

T = TypeVar("T")


class Mailbox(Generic[T]):
    """Common part: a lock, a condition, counters. Subclasses store the items."""

    def __init__(self) -> None:
        self._cond = threading.Condition(threading.Lock())
        self._received = 0
        self._closed = False

    # -- producer side (Zenoh callback thread) -------------------------------------------
    def put(self, item: T) -> None:
        """Store ``item`` and wake waiters. Never blocks beyond a short lock."""
        with self._cond:
            self._store(item)
            self._received += 1
            self._cond.notify_all()

    def __call__(self, item: T) -> None:
        """A mailbox is itself a callback: ``subscribe(key, mailbox)``."""
        self.put(item)

    # -- consumer side ---------------------------------------------------------------------
    def take(self) -> T | None:
        """The next item (removing it), or ``None`` if there is none. Never blocks."""
        with self._cond:
            return self._take()

    def wait(self, timeout: float | None = None) -> bool:
        """Block until an item is available to :meth:`take` (or ``close``); False on timeout.

        Level-triggered: returns True at once if an untaken item is already there, so a
        sample that arrived between two calls is never missed.
        """
        with self._cond:
            self._cond.wait_for(lambda: self._pending() > 0 or self._closed, timeout)
            return self._pending() > 0

    def get(self, timeout: float | None = None) -> T | None:
        """``wait(timeout)`` then ``take()``: the next item, or ``None`` on timeout."""
        with self._cond:
            self._cond.wait_for(lambda: self._pending() > 0 or self._closed, timeout)
            return self._take()

    def wait_received(self, count: int, timeout: float | None = None) -> bool:
        """Block until at least ``count`` items were put in total (taken or not)."""
        with self._cond:
            return self._cond.wait_for(lambda: self._received >= count or self._closed, timeout)

    def close(self) -> None:
        """Wake every waiter for good (used when the subscription ends)."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    @property
    def received(self) -> int:
        """Items put since creation."""
        with self._cond:
            return self._received

    def __len__(self) -> int:
        with self._cond:
            return self._pending()

    # -- storage, called with the lock held --------------------------------------------------
    def _store(self, item: T) -> None:
        raise NotImplementedError

    def _take(self) -> T | None:
        raise NotImplementedError

    def _pending(self) -> int:
        raise NotImplementedError


class LatestMailbox(Mailbox[T]):
    """Keeps the newest item only; ``take`` consumes it, ``peek`` does not."""

    def __init__(self) -> None:
        super().__init__()
        self._item: T | None = None
        self._fresh = False
        self._overwritten = 0

    def _store(self, item: T) -> None:
        if self._fresh:
            self._overwritten += 1
        self._item = item
        self._fresh = True

    def _take(self) -> T | None:
        if not self._fresh:
            return None
        self._fresh = False
        return self._item

    def _pending(self) -> int:
        return 1 if self._fresh else 0

    def peek(self) -> T | None:
        """The newest item ever received (taken or not), or ``None`` before the first."""
        with self._cond:
            return self._item

    @property
    def overwritten(self) -> int:
        """Items replaced by a newer one before anybody took them."""
        with self._cond:
            return self._overwritten


class FifoMailbox(Mailbox[T]):
    """Bounded FIFO of ``maxlen`` items; overflow drops the oldest and counts it."""

    def __init__(self, maxlen: int = 64) -> None:
        if not isinstance(maxlen, int) or maxlen < 1:
            raise ValueError(f"maxlen: must be a positive int, got {maxlen!r}")
        super().__init__()
        self._items: deque[T] = deque()
        self._maxlen = maxlen
        self._dropped = 0

    def _store(self, item: T) -> None:
        if len(self._items) >= self._maxlen:
            self._items.popleft()
            self._dropped += 1
        self._items.append(item)

    def _take(self) -> T | None:
        return self._items.popleft() if self._items else None

    def _pending(self) -> int:
        return len(self._items)

    def drain(self) -> list[T]:
        """Every pending item, oldest first, emptying the mailbox."""
        with self._cond:
            items = list(self._items)
            self._items.clear()
            return items

    @property
    def maxlen(self) -> int:
        return self._maxlen

    @property
    def dropped(self) -> int:
        """Items discarded because the FIFO was full (the oldest go first)."""
        with self._cond:
            return self._dropped
