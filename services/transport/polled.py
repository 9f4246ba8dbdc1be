"""`PolledSubscription`: samples kept by Zenoh, taken by the loop thread itself.

A subscription with a Python callback costs a thread hop per sample: zenoh-python runs
the callback on a Python thread of its own, which has to be woken and has to take the GIL
from the control loop (docs/performance.md, "Realtime settings"). Here Zenoh stores the
samples in a bounded ring (``zenoh.handlers.RingChannel``: when full, the oldest sample
goes, the network thread never blocks) and the loop takes them when it wants them:

- :meth:`try_recv` never blocks (``None`` when empty);
- :meth:`recv` blocks with the GIL released until a sample arrives or somebody calls
  :meth:`wake`, which puts a random token of this subscription on its key with
  session-local destination only (no other process ever sees it, and no sender can forge
  it); :meth:`is_wake` tells it from a message. A closed session ends the wait with
  ``None``.

Only the thread that owns the loop may call :meth:`try_recv` and :meth:`recv`; :meth:`wake`
may be called from any thread.
"""

from __future__ import annotations

import os
import threading

import zenoh

__all__ = ["PolledSubscription"]


class PolledSubscription:
    """A subscriber on ``key`` whose samples the owner takes (see the module docstring)."""

    def __init__(self, session: zenoh.Session, key: str, capacity: int) -> None:
        if not isinstance(capacity, int) or capacity < 1:
            raise ValueError(f"capacity: must be a positive int, got {capacity!r}")
        self.key = key
        self._sub = session.declare_subscriber(key, zenoh.handlers.RingChannel(capacity))
        self._waker = session.declare_publisher(
            key, allowed_destination=zenoh.Locality.SESSION_LOCAL)
        self._wake_lock = threading.Lock()
        self._token = b"\x00wake" + os.urandom(12)
        self._closed = False

    def try_recv(self) -> bytes | None:
        """The payload of the oldest kept sample, or ``None`` if there is none."""
        if self._closed:
            return None
        try:
            sample = self._sub.try_recv()
        except zenoh.ZError:  # session closed
            self._closed = True
            return None
        return None if sample is None else sample.payload.to_bytes()

    def recv(self) -> bytes | None:
        """Block until a sample (its payload) or a wake-up (see :meth:`is_wake`); ``None``
        once the session is closed."""
        if self._closed:
            return None
        try:
            return self._sub.recv().payload.to_bytes()
        except zenoh.ZError:
            self._closed = True
            return None

    def is_wake(self, payload: bytes) -> bool:
        """True if ``payload`` is this subscription's wake-up, not a message."""
        return payload == self._token

    def wake(self) -> None:
        """Make a blocked :meth:`recv` return (a wake-up payload); from any thread."""
        with self._wake_lock:
            if self._closed:
                return
            try:
                self._waker.put(self._token)
            except zenoh.ZError:
                self._closed = True

    @property
    def closed(self) -> bool:
        return self._closed

    def undeclare(self) -> None:
        """End the subscription (from the owning thread, not while it is in :meth:`recv`)."""
        with self._wake_lock:
            if self._closed:
                return
            self._closed = True
            for entity in (self._waker, self._sub):
                try:
                    entity.undeclare()
                except zenoh.ZError:  # session already closed
                    pass
