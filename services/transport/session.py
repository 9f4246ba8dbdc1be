"""`Transport`: the one object that owns a Zenoh session for a service.

Everything a service sends or receives goes through here, so that key expressions (prefix,
cell), QoS and the receive discipline (mailboxes, never blocking Zenoh's thread) are the same
everywhere. Payloads are bytes both ways; the message schemas live in teleop_core.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Any

import zenoh

from services.transport.keys import KeySpace, StreamKey, parse_key
from services.transport.polled import PolledSubscription
from services.transport.presence import PresenceCallback, PresenceWatcher
from services.transport.qos import QosPreset, qos_for_stream
from teleop_config.transport import ZenohConfig, apply_runtime, to_zenoh_config

__all__ = ["Publisher", "Subscription", "Transport"]

log = logging.getLogger(__name__)

Sink = Callable[[Any], None]


class Publisher:
    """A declared publisher on one key with one QoS preset; ``put(bytes)`` never blocks."""

    __slots__ = ("_pub", "key", "qos")

    def __init__(self, pub: zenoh.Publisher, key: str, qos: QosPreset) -> None:
        self._pub = pub
        self.key = key
        self.qos = qos

    def put(self, payload: bytes) -> None:
        """Send ``payload`` (congestion control DROP: a full queue drops, it does not wait)."""
        self._pub.put(payload)

    @property
    def matched(self) -> bool:
        """True if some subscriber on the network matches this key now."""
        return bool(self._pub.matching_status.matching)

    def wait_matched(self, timeout: float | None = None) -> bool:
        """Block until a matching subscriber exists (start-up handshake); False on timeout."""
        event = threading.Event()
        listener = self._pub.declare_matching_listener(
            lambda status: event.set() if status.matching else None
        )
        try:
            return self.matched or event.wait(timeout)
        finally:
            listener.undeclare()

    def close(self) -> None:
        try:
            self._pub.undeclare()
        except zenoh.ZError:  # session already closed
            pass


class Subscription:
    """A subscriber that hands each sample's payload (bytes) to a sink; see ``Transport``."""

    def __init__(self, key: str, sink: Sink, with_key: bool) -> None:
        self.key = key
        self.errors = 0
        self._sink = sink
        self._with_key = with_key
        self._sub: zenoh.Subscriber | None = None

    def _deliver(self, sample: zenoh.Sample) -> None:
        # Runs on Zenoh's callback thread: convert, hand over, return.
        if sample.kind != zenoh.SampleKind.PUT:
            return
        payload = sample.payload.to_bytes()
        try:
            if self._with_key:
                self._sink((str(sample.key_expr), payload))
            else:
                self._sink(payload)
        except Exception:  # a faulty sink must not stop delivery of later samples
            self.errors += 1
            log.exception("subscriber sink failed on %s", sample.key_expr)

    def undeclare(self) -> None:
        if self._sub is not None:
            try:
                self._sub.undeclare()
            except zenoh.ZError:  # session already closed
                pass
            self._sub = None


class Transport:
    """Owns one Zenoh session: publishers, subscriptions, presence; a context manager.

    >>> with Transport(ZenohConfig(prefix="test-1234")) as tr:   # doctest: +SKIP
    ...     pub = tr.publisher(tr.key("master", "pose"))
    ...     box = LatestMailbox(); tr.subscribe(tr.key("slave", "pose"), box)
    ...     pub.put(b"..."); box.wait(0.01)
    """

    def __init__(self, config: ZenohConfig | None = None) -> None:
        self.config = config if config is not None else ZenohConfig()
        self.keys = KeySpace(self.config.prefix, self.config.cell)
        self._session: zenoh.Session | None = None
        self._watchers: list[PresenceWatcher] = []

    # -- life cycle ------------------------------------------------------------------------
    def open(self) -> Transport:
        if self._session is None:
            with apply_runtime(self.config):
                self._session = zenoh.open(to_zenoh_config(self.config))
        return self

    def close(self, timeout_s: float | None = None) -> None:
        """Close the session; every publisher, subscriber and token goes with it.

        ``timeout_s``: give up waiting after that long (the close goes on in a daemon
        thread): a session linked to a frozen peer waits ~10 s for it, which a command
        that is about to exit need not (``teleop estop``)."""
        for watcher in self._watchers:
            watcher.close()
        self._watchers.clear()
        if self._session is None:
            return
        session, self._session = self._session, None

        def close_session() -> None:
            try:
                session.close()
            except zenoh.ZError as exc:  # a frozen peer does not answer the close
                log.warning("closing the Zenoh session: %s", exc)

        if timeout_s is None:
            close_session()
            return
        closer = threading.Thread(target=close_session, name="zenoh-close", daemon=True)
        closer.start()
        closer.join(timeout_s)

    def __enter__(self) -> Transport:
        return self.open()

    def __exit__(self, *_exc: object) -> None:
        self.close()

    @property
    def session(self) -> zenoh.Session:
        """The raw session (for what this adapter does not wrap)."""
        if self._session is None:
            raise RuntimeError("transport is not open (use 'with Transport(...)' or .open())")
        return self._session

    @property
    def zid(self) -> str:
        return str(self.session.zid())

    def peers(self) -> list[str]:
        """Zenoh ids of the peers this session is connected to."""
        return [str(z) for z in self.session.info.peers_zid()]

    # -- keys ------------------------------------------------------------------------------
    def key(self, side: str, stream: str) -> StreamKey:
        """The key of ``stream`` on ``side`` in this transport's cell."""
        return self.keys.key(side, stream)

    def _own(self, key: StreamKey | str) -> str:
        expr = str(key)
        if not self.keys.owns(expr):
            raise ValueError(
                f"key: {expr!r} is outside this transport's prefix {self.keys.prefix!r}"
            )
        return expr

    # -- data ------------------------------------------------------------------------------
    def publisher(self, stream_key: StreamKey | str, qos: QosPreset | None = None) -> Publisher:
        """Declare a publisher; ``qos`` defaults to the preset of the key's stream class."""
        expr = self._own(stream_key)
        if qos is None:
            parsed = stream_key if isinstance(stream_key, StreamKey) else None
            parsed = parsed or parse_key(expr, prefix=self.keys.prefix)
            qos = qos_for_stream(parsed.stream)
        pub = self.session.declare_publisher(expr, **qos.publisher_kwargs())
        return Publisher(pub, expr, qos)

    def subscribe(
        self, key: StreamKey | str, sink: Sink, *, with_key: bool = False
    ) -> Subscription:
        """Deliver every sample on ``key`` (wildcards allowed) to ``sink``.

        ``sink`` is a :class:`~services.transport.mailbox.Mailbox` or any quick callable; it
        gets the payload as ``bytes``, or ``(key, bytes)`` with ``with_key=True``. It runs on
        Zenoh's callback thread and must not block: put into a mailbox and return.
        """
        expr = self._own(key)
        if not callable(sink):
            raise TypeError(f"sink: expected a Mailbox or a callable, got {type(sink).__name__}")
        subscription = Subscription(expr, sink, with_key)
        subscription._sub = self.session.declare_subscriber(expr, subscription._deliver)
        return subscription

    def subscribe_polled(self, key: StreamKey | str, capacity: int = 256) -> PolledSubscription:
        """Samples on ``key`` kept in a ring of ``capacity`` for the loop thread to take
        (:class:`~services.transport.polled.PolledSubscription`): no callback thread."""
        return PolledSubscription(self.session, self._own(key), capacity)

    # -- presence --------------------------------------------------------------------------
    def declare_presence(self, side: str, service: str) -> zenoh.LivelinessToken:
        """Announce ``<side>/<service>`` with a liveliness token (undeclare it, or close)."""
        key = self.keys.presence_key(side, service)
        return self.session.liveliness().declare_token(key.expr)

    def watch_presence(
        self, on_join: PresenceCallback | None = None, on_leave: PresenceCallback | None = None
    ) -> PresenceWatcher:
        """A watcher of this cell's presence tokens; closed with the transport."""
        watcher = PresenceWatcher(self.session, self.keys, on_join, on_leave)
        self._watchers.append(watcher)
        return watcher
