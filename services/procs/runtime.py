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

from services.procs.channels import channel_for
from services.procs.inbox import Inbox
from services.stopping import install
from services.telemetry import TelemetryWriter
from services.transport import Transport
from services.transport.site_link import (
    SiteLinkPublisher,
    SiteLinkSource,
    TeePublisher,
    default_dir,
    socket_path,
)
from services.wire import StreamPublisher
from teleop_config.names import EXTRA_SERVICES, SERVICES, SIDE_OF
from teleop_kernels.wire import warm_up as wire_warm_up
from teleop_wire import RejectionCounters

__all__ = ["LockstepStuck", "ServiceRuntime"]

log = logging.getLogger(__name__)


def _nonzero(counts: dict[str, int]) -> dict[str, int]:
    return {k: v for k, v in counts.items() if v}


class LockstepStuck(RuntimeError):
    """A lockstep wait ran out its timeout while its stream kept arriving and every
    message of it was rejected: nothing that sender sends can be used, so the run cannot go
    on (a frozen or gone sender, which sends nothing, is waited for instead)."""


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
        return StreamPublisher(TeePublisher(pub, zenoh) if zenoh_too else pub, self.sender_id)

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
