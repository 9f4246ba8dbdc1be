"""What every service process shares: transport, presence, counters, telemetry, stop.

A :class:`ServiceRuntime` opens the Zenoh session of its config, declares the service's
liveliness token (``<side>/presence/<name>``), watches the presence of the cell's other
services, and offers per-stream publishers, decoded-and-filtered inboxes and the telemetry
writer. SIGINT/SIGTERM set :attr:`stop`; loops check it every tick.
"""

from __future__ import annotations

import logging
import signal
import threading
import time

from services.names import EXTRA_SERVICES, SERVICES, SIDE_OF
from services.procs.channels import channel_for
from services.stopping import install
from services.telemetry import TelemetryWriter
from services.transport import FifoMailbox, LatestMailbox, PolledSubscription, Transport
from services.transport.site_link import (
    SiteLinkPublisher,
    SiteLinkSource,
    default_dir,
    socket_path,
)
from services.wire import StreamPublisher
from teleop_kernels.wire import HotDecoder
from teleop_kernels.wire import warm_up as wire_warm_up
from teleop_wire import RejectionCounters, StreamFilter, receive

__all__ = ["Inbox", "LockstepStuck", "ServiceRuntime"]

log = logging.getLogger(__name__)


def _nonzero(counts: dict[str, int]) -> dict[str, int]:
    return {k: v for k, v in counts.items() if v}


class LockstepStuck(RuntimeError):
    """A lockstep wait ran out its timeout while its stream kept arriving and every
    message of it was rejected: nothing that sender sends can be used, so the run cannot go
    on (a frozen or gone sender, which sends nothing, is waited for instead)."""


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


#: Telemetry rows per batch in realtime: a large batch is one long flush that makes the
#: controllers miss periods (docs/performance.md, "Realtime settings"). Lockstep keeps 100
#: (fewer messages).
REALTIME_TELEMETRY_BATCH = 10

#: Site-link messages a lockstep sender keeps while its receiver's queue is full
#: (SiteLinkPublisher's backlog): as many as a lockstep inbox holds.
LOCKSTEP_BACKLOG = 256

#: How often the runtime's waker thread checks for polled waits that have timed out.
WAKER_PERIOD_S = 0.01


#: Zenoh's transmission queue for a realtime loop service (the user's ``json5_overrides``
#: win). With Zenoh's defaults (2 batches per priority; a DROP put into a full queue waits
#: 1 ms) a loop's put blocked whenever Zenoh's worker had not run for a while; 8 batches
#: for REAL_TIME and 100 µs keep the put short (docs/performance.md, "Realtime settings").
REALTIME_TX_QUEUE = {
    "transport/link/tx/queue/size/real_time": 8,
    "transport/link/tx/queue/congestion_control/drop/wait_before_drop": 100,
}


def _transport_config(config):
    if config.run.clock != "realtime":
        return config.transport
    overrides = {**REALTIME_TX_QUEUE, **config.transport.json5_overrides}
    return config.transport.model_copy(update={"json5_overrides": overrides})


class _Both:
    """One stream put on the site link and on Zenoh."""

    def __init__(self, link: SiteLinkPublisher, zenoh) -> None:
        self.link, self.zenoh = link, zenoh

    def put(self, payload: bytes) -> None:
        self.link.put(payload)
        self.zenoh.put(payload)

    def wait_matched(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        return self.link.wait_matched(timeout) and self.zenoh.wait_matched(
            max(0.0, deadline - time.monotonic()))


class ServiceRuntime:
    """The environment of one service process (see the module docstring)."""

    def __init__(self, config, name: str) -> None:
        if name not in SERVICES + EXTRA_SERVICES:
            raise ValueError(f"service: unknown {name!r}; known: {SERVICES + EXTRA_SERVICES}")
        wire_warm_up()  # the inboxes' decode checks, loaded before this service is present
        self.config = config
        self.name = name
        self.side = SIDE_OF[name]
        self.stop = threading.Event()
        self.counters = RejectionCounters()
        #: Lockstep waits that ran out their ``run.lockstep_timeout_s`` (see
        #: :meth:`lockstep_timeout`); a healthy run has none.
        self.lockstep_timeouts = 0
        self.transport = Transport(_transport_config(config)).open()
        self._token = self.transport.declare_presence(self.side, name)
        self.presence = self.transport.watch_presence()
        self.sender_id = f"{config.cell}/{name}"
        self.telemetry = None
        self._polled: list[Inbox] = []
        self._site_links: list = []  # SiteLinkSource / SiteLinkPublisher, closed at the end
        self._waker = threading.Thread(target=self._wake_loop, name="inbox-waker", daemon=True)
        self._waker_stop = threading.Event()
        if name in SERVICES:
            key = self.transport.key(self.side, f"telemetry/{name}")
            batch = 100 if config.run.clock == "sim" else REALTIME_TELEMETRY_BATCH
            self.telemetry = TelemetryWriter(name, self.transport.publisher(key).put,
                                             batch_ticks=batch,
                                             phase=SERVICES.index(name) / len(SERVICES),
                                             live=self.live, sender_id=self.sender_id)

    def install_signal_handlers(self) -> None:
        # SIGINT/SIGTERM set self.stop without taking a lock in the handler (a second signal
        # while stopping deadlocked on the event's lock); further ones are ignored, and the
        # process exits at most services.stopping.STOP_GRACE_S after the first.
        install(self.stop, name=self.name, signals=(signal.SIGINT, signal.SIGTERM))

    def _site_link(self, side: str, stream: str):
        """The socket path of a site-local stream (``hw/...`` of this service's own side)
        when the site link is on (``transport.site_link = "unix"``), else None."""
        cfg = self.config
        if (cfg.transport.site_link != "unix" or side != self.side
                or not stream.startswith("hw/")):
            return None
        directory = cfg.transport.site_link_dir or default_dir()
        return socket_path(directory, str(self.transport.key(side, stream)))

    def publisher(self, side: str, stream: str, *, zenoh_too: bool = False) -> StreamPublisher:
        """The stream's publisher: the site link for a site-local stream when it is on, with
        ``zenoh_too`` on Zenoh as well (the same bytes: a lockstep hardware's joint states,
        which pace the other site's hardware), else Zenoh."""
        path = self._site_link(side, stream)
        if path is None or zenoh_too:
            zenoh = self.transport.publisher(self.transport.key(side, stream))
            if path is None:
                return StreamPublisher(zenoh, self.sender_id)
        lockstep = self.config.run.clock != "realtime"
        pub = SiteLinkPublisher(path, backlog=LOCKSTEP_BACKLOG if lockstep else 0)
        self._site_links.append(pub)
        return StreamPublisher(_Both(pub, zenoh) if zenoh_too else pub, self.sender_id)

    def inbox(self, side: str, stream: str, expected_type, *, fifo: bool,
              sender: str | None = None) -> Inbox:
        expected = None if sender is None else f"{self.config.cell}/{sender}"
        channel = channel_for(self.config, f"{side}/{stream}", self.name)
        key = self.transport.key(side, stream)
        path = self._site_link(side, stream)
        if path is not None:
            source = SiteLinkSource(path)
            self._site_links.append(source)
        else:
            source = self.transport.subscribe_polled(key)
        inbox = Inbox(expected_type, self.counters, fifo, expected, channel=channel,
                      source=source, stream=f"{side}/{stream}")
        self._polled.append(inbox)
        if not self._waker.is_alive():
            self._waker.start()
        return inbox

    def _wake_loop(self) -> None:
        while not self._waker_stop.wait(WAKER_PERIOD_S):
            now = time.monotonic()
            for inbox in list(self._polled):
                inbox.wake_if_due(now)

    def lockstep_timeout(self, waited_for: str, inbox: Inbox | None = None,
                         mark: tuple[int, int] | None = None) -> None:
        """Count and log a lockstep wait that ran out its timeout, naming what it waited
        for (a stream and tick); the loop then goes on without it. If ``inbox`` received
        messages since ``mark`` (its :meth:`Inbox.progress` when the wait began) and
        rejected every one, raise :class:`LockstepStuck` instead: the service exits 3."""
        self.lockstep_timeouts += 1
        if inbox is not None and mark is not None:
            refused, accepted = inbox.progress()
            if refused > mark[0] and accepted == mark[1]:
                raise LockstepStuck(
                    f"{self.name}: no {waited_for} within the lockstep timeout "
                    f"({self.config.run.lockstep_timeout_s:.1f} s): all {refused - mark[0]} "
                    f"messages of {inbox.stream} that arrived meanwhile were rejected "
                    f"(rejections so far: {_nonzero(self.counters.snapshot())}); "
                    "the run cannot go on")
        log.warning("%s: no %s within the lockstep timeout (%.1f s); %d so far", self.name,
                    waited_for, self.config.run.lockstep_timeout_s, self.lockstep_timeouts)

    def live(self) -> dict:
        """The counters every telemetry batch carries (``teleop status``): this process's
        CPU time so far, its rejections, resyncs and lockstep timeouts."""
        return {"cpu_s": round(time.process_time(), 6), "rejected": self.counters.total(),
                "resyncs": self.counters.resyncs, "lockstep_timeouts": self.lockstep_timeouts}

    def finals(self, **extra) -> dict:
        """What every loop service reports when it ends: its rejections, resyncs and
        lockstep timeouts, with ``extra`` (its loop's summary)."""
        return {**extra, "rejected": self.counters.snapshot(), "resyncs": self.counters.resyncs,
                "lockstep_timeouts": self.lockstep_timeouts}

    def alive(self, service: str) -> bool:
        return self.presence.is_alive(f"{SIDE_OF[service]}/{service}")

    def wait_for(self, services, timeout: float) -> bool:
        names = [f"{SIDE_OF[s]}/{s}" for s in services]
        return self.presence.wait_for(names, timeout)

    def close(self, final: dict | None = None) -> None:
        try:
            if self.telemetry is not None:
                self.telemetry.flush(final)
                # The last batch is queued (telemetry is batched, not express); closing the
                # session at once can discard it, and the recorder would wait for it.
                time.sleep(0.25)
        finally:
            self._waker_stop.set()
            for link in self._site_links:
                link.undeclare()
            self._token.undeclare()
            self.transport.close()
