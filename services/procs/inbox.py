"""``Inbox``: the messages of one stream, decoded, filtered and counted, for a loop to take.

What :meth:`services.procs.runtime.ServiceRuntime.inbox` builds for every stream a service
reads (its sources and fault channels: the class docstring).
"""

from __future__ import annotations

import logging
import threading
import time

from services.transport import FifoMailbox, LatestMailbox, PolledSubscription
from teleop_kernels.wire import HotDecoder
from teleop_wire import RejectionCounters, StreamFilter, receive

__all__ = ["Inbox"]

log = logging.getLogger(__name__)


class Inbox:
    """Messages of one stream, decoded, filtered and counted.

    Items are ``(rx_ns, msg, extra_ticks)``. Fed one of two ways:

    - *polled* (``source`` a :class:`~services.transport.PolledSubscription` or a site
      link's :class:`~services.transport.site_link.SiteLinkSource`: what
      :meth:`ServiceRuntime.inbox` builds, in both clocks): the source keeps the payloads
      and the loop thread decodes them when it calls :meth:`take`, :meth:`get`,
      :meth:`drain` or :meth:`wait` — no callback thread, no GIL hand-over per sample
      (docs/performance.md, "Realtime settings"; in lockstep it made the cell's tick ~60 µs
      of CPU cheaper per service);
    - *callback* (``source=None``): the inbox is itself the sink of a Zenoh callback (tools
      and tests that subscribe themselves).

    ``channel`` (optional) sits between the network and the decoder: ``channel(payload,
    deliver)`` calls ``deliver(payload, extra_ticks)`` zero or more times, now or later —
    the hook of the fault-injection layer (:mod:`services.faults`): loss, duplication,
    corruption, delay. In lockstep a delay is carried as ``extra_ticks`` (the message
    becomes visible that many ticks later), in realtime the channel holds the message and
    :meth:`pump` releases it once due (the runtime's waker ends a blocked :meth:`wait` then).
    """

    def __init__(self, expected_type, counters: RejectionCounters, fifo: bool,
                 expected_sender: str | None = None, maxlen: int = 256, channel=None,
                 source: PolledSubscription | None = None, stream: str | None = None) -> None:
        self.filter = StreamFilter(expected_type=expected_type, expected_sender=expected_sender)
        self._hot = HotDecoder.of(expected_type, expected_sender)
        self.stream = stream or f"{getattr(expected_type, '__name__', expected_type)} from " \
                                f"{expected_sender or 'any sender'}"
        self._on_resync = lambda msg: log.warning(
            "%s: stream resynchronised to a new track at seq %d (a restarted sender, the end "
            "of an outage, or a forged burst); %d so far", self.stream, msg.seq,
            self.filter.resyncs)
        self.counters = counters
        self.box = FifoMailbox(maxlen) if fifo else LatestMailbox()
        self._lock = threading.Lock()
        self._channel = channel
        self._release = getattr(channel, "release", None)  # a realtime delaying channel
        self._source = source
        self._wait_until: float | None = None
        self._extra_ticks = 0
        #: Payloads that yielded no message (rejected, or held for a candidate track).
        self.refused = 0

    def __call__(self, payload: bytes) -> None:
        if self._channel is None:
            self.deliver(payload, 0)
        else:
            self._channel(payload, self.deliver)

    def deliver(self, payload: bytes, extra_ticks: int = 0) -> None:
        # No now_ns: the filter's continuity bound stays its fixed 0.5 s of stamps, so that
        # what a lockstep run accepts never depends on the wall clock (widened by the time
        # waited, a slow TLS-router cell lost bit-for-bit equality with the reference); a
        # sender paused for longer is taken back after its 5th message (a resync, logged),
        # and the four held until then are delivered first (lockstep needs every tick's).
        with self._lock:
            self._extra_ticks = extra_ticks  # for _put_released (no closure per message)
            msg = receive(payload, self.filter, self.counters, now_ns=None,
                          on_resync=self._on_resync, on_release=self._put_released,
                          hot=self._hot)
        if msg is not None:
            self.box.put((time.monotonic_ns(), msg, extra_ticks))
        else:
            self.refused += 1

    def progress(self) -> tuple[int, int]:
        """``(refused, accepted)`` so far: a lockstep wait marks it when it starts."""
        return self.refused, self.box.received

    def _put_released(self, held) -> None:
        """A message the filter held for a new track, delivered once the track is confirmed
        (called inside :meth:`deliver`, under its lock)."""
        self.box.put((time.monotonic_ns(), held, self._extra_ticks))

    def pump(self, first: bytes | None = None) -> None:
        """Decode ``first`` (a payload already received) and what Zenoh kept for this inbox
        (polled inboxes; the loop thread only)."""
        source = self._source
        if source is None:
            return
        payload = first if first is not None else source.try_recv()
        while payload is not None:
            if not source.is_wake(payload):
                self(payload)
            payload = source.try_recv()
        if self._release is not None:  # held (delayed) messages now due
            self._release(self.deliver)

    def take(self):
        """The next item, or ``None``; never blocks."""
        self.pump()
        return self.box.take()

    def get(self, timeout: float):
        """The next item, waiting up to about ``timeout`` s for one (``None`` after that).

        Polled: a loop that is ahead of its stream (the usual case) goes straight to the
        blocking receive, which returns at once when a payload is queued, and drains the
        rest after it: one empty poll of the source per item, where ``take`` then ``wait``
        then ``take`` make three."""
        if self._source is None:
            return self.box.get(timeout)
        if len(self.box):
            return self.take()  # the newest: what the source queued since comes first
        self.wait(timeout)
        return self.box.take()

    def drain(self) -> list:
        """Every pending item, oldest first (FIFO inboxes)."""
        self.pump()
        return self.box.drain()

    def wait(self, timeout: float) -> bool:
        """Block until an item can be taken; False after about ``timeout`` s without one
        (polled: the runtime's waker ends the wait, so allow it ``WAKER_PERIOD_S`` more)."""
        if self._source is None:
            return self.box.wait(timeout)
        if len(self.box):
            return True
        # No pump first: recv() returns at once when Zenoh holds a sample (then pump drains
        # the rest), so a take() just before costs no second look at the ring. A payload
        # that yields no item (rejected, or a wake-up before the deadline) waits on.
        self._wait_until = until = time.monotonic() + timeout
        try:
            while True:
                payload = self._source.recv()
                if payload is None:  # the session is closed
                    return False
                self.pump(payload)
                if len(self.box):
                    return True
                if time.monotonic() >= until:
                    return False
        finally:
            self._wait_until = None

    def wake_if_due(self, now: float) -> None:
        """Called by the runtime's waker thread: end a :meth:`wait` that has timed out, or
        one that a delayed message (held by the channel) is now due to end."""
        until = self._wait_until
        if until is None or self._source is None:
            return
        due = None if self._release is None else self._channel.next_due
        if now >= until or (due is not None and now >= due):
            self._source.wake()
