"""Presence: one Zenoh liveliness token per service, and a watcher of the tokens of a cell.

A service announces itself with a token at ``<prefix>/<cell>/<side>/presence/<service>``; it
disappears when the service undeclares it, closes its session, or its process dies (the TCP
link drops: noticed in milliseconds). A *frozen* process keeps its link open, so Zenoh notices
it only after its lease (10 s by default). Presence is therefore for start-up ("are the peers
there yet?") and for diagnostics; the application watchdog (teleop_core safety), which looks
at message stamps and sequence numbers, decides when a peer is stale, long before the lease.

Services are named ``"<side>/<service>"``, e.g. ``"master/control"``, ``"slave/hw"``.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Iterable

import zenoh

from services.transport.keys import PRESENCE, KeySpace

__all__ = ["PresenceWatcher", "service_name"]

log = logging.getLogger(__name__)

PresenceCallback = Callable[[str], None]


def service_name(side: str, service: str) -> str:
    """The presence name ``"<side>/<service>"``."""
    return f"{side}/{service}"


class PresenceWatcher:
    """The set of alive services of one cell, kept by a liveliness subscriber (history=True).

    ``on_join(name)`` / ``on_leave(name)`` run on Zenoh's callback thread: keep them short
    (set an event, put in a mailbox). The subscriber's history delivers the tokens that already
    exist when the watcher starts, as joins.
    """

    def __init__(
        self,
        session: zenoh.Session,
        keyspace: KeySpace,
        on_join: PresenceCallback | None = None,
        on_leave: PresenceCallback | None = None,
    ) -> None:
        self._keyspace = keyspace
        self._on_join = on_join
        self._on_leave = on_leave
        self._cond = threading.Condition(threading.Lock())
        self._alive: set[str] = set()
        self._joins = 0
        self._leaves = 0
        self.callback_errors = 0
        self._sub = session.liveliness().declare_subscriber(
            keyspace.presence_pattern, self._on_sample, history=True
        )

    def _on_sample(self, sample: zenoh.Sample) -> None:
        try:
            key = self._keyspace.parse(str(sample.key_expr))
        except ValueError:
            log.warning("presence: ignoring malformed key %s", sample.key_expr)
            return
        name = service_name(key.side, key.stream[len(PRESENCE) + 1 :])
        joined = sample.kind == zenoh.SampleKind.PUT
        with self._cond:
            if joined:
                self._alive.add(name)
                self._joins += 1
            else:
                self._alive.discard(name)
                self._leaves += 1
            self._cond.notify_all()
        callback = self._on_join if joined else self._on_leave
        if callback is not None:
            try:
                callback(name)
            except Exception:  # a faulty user callback must not kill presence tracking
                self.callback_errors += 1
                log.exception("presence callback failed for %s", name)

    @property
    def alive(self) -> frozenset[str]:
        """Names of the services whose token is currently visible."""
        with self._cond:
            return frozenset(self._alive)

    def is_alive(self, name: str) -> bool:
        with self._cond:
            return name in self._alive

    @property
    def joins(self) -> int:
        """Join events seen (including those replayed from history)."""
        with self._cond:
            return self._joins

    @property
    def leaves(self) -> int:
        with self._cond:
            return self._leaves

    def wait_for(self, names: Iterable[str], timeout: float | None = None) -> bool:
        """Block until every service in ``names`` is alive; False on timeout."""
        wanted = _names(names)
        with self._cond:
            return self._cond.wait_for(lambda: wanted <= self._alive, timeout)

    def wait_gone(self, names: Iterable[str], timeout: float | None = None) -> bool:
        """Block until none of ``names`` is alive; False on timeout."""
        wanted = _names(names)
        with self._cond:
            return self._cond.wait_for(lambda: not (wanted & self._alive), timeout)

    def missing(self, names: Iterable[str]) -> frozenset[str]:
        """Those of ``names`` that are not alive now (for error messages after a timeout)."""
        with self._cond:
            return frozenset(_names(names) - self._alive)

    def close(self) -> None:
        """Stop watching (idempotent)."""
        try:
            self._sub.undeclare()
        except zenoh.ZError:  # session already closed
            pass


def _names(names: Iterable[str]) -> set[str]:
    out = set()
    for name in [names] if isinstance(names, str) else names:
        if not isinstance(name, str) or name.count("/") != 1:
            raise ValueError(f"names: {name!r} is not '<side>/<service>'")
        out.add(name)
    return out
