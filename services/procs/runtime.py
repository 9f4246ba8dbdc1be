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

from services.procs import EXTRA_SERVICES, SERVICES, SIDE_OF
from services.procs.channels import channel_for
from services.telemetry import TelemetryWriter
from services.transport import FifoMailbox, LatestMailbox, Transport
from services.wire import StreamPublisher
from teleop_core.messages import RejectionCounters, StreamFilter, receive

__all__ = ["Inbox", "ServiceRuntime"]

log = logging.getLogger(__name__)


class Inbox:
    """Messages of one stream, decoded, filtered and counted on Zenoh's thread.

    Items are ``(rx_ns, msg, extra_ticks)``. ``channel`` (optional) sits between the network
    and the decoder: ``channel(payload, deliver)`` calls ``deliver(payload, extra_ticks)``
    zero or more times, now or later — the hook of the fault-injection layer
    (:mod:`services.faults`): loss, duplication, corruption, delay. In lockstep a delay is
    carried as ``extra_ticks`` (the message becomes visible that many ticks later), in
    realtime the channel delivers later on the wall clock.
    """

    def __init__(self, expected_type, counters: RejectionCounters, fifo: bool,
                 expected_sender: str | None = None, maxlen: int = 256, channel=None) -> None:
        self.filter = StreamFilter(expected_type=expected_type, expected_sender=expected_sender)
        self.counters = counters
        self.box = FifoMailbox(maxlen) if fifo else LatestMailbox()
        self._lock = threading.Lock()
        self._channel = channel

    def __call__(self, payload: bytes) -> None:
        if self._channel is None:
            self.deliver(payload, 0)
        else:
            self._channel(payload, self.deliver)

    def deliver(self, payload: bytes, extra_ticks: int = 0) -> None:
        with self._lock:
            msg = receive(payload, self.filter, self.counters)
        if msg is not None:
            self.box.put((time.monotonic_ns(), msg, extra_ticks))


class ServiceRuntime:
    """The environment of one service process (see the module docstring)."""

    def __init__(self, config, name: str) -> None:
        if name not in SERVICES + EXTRA_SERVICES:
            raise ValueError(f"service: unknown {name!r}; known: {SERVICES + EXTRA_SERVICES}")
        self.config = config
        self.name = name
        self.side = SIDE_OF[name]
        self.stop = threading.Event()
        self.counters = RejectionCounters()
        self.transport = Transport(config.transport).open()
        self._token = self.transport.declare_presence(self.side, name)
        self.presence = self.transport.watch_presence()
        self.sender_id = f"{config.cell}/{name}"
        self.telemetry = None
        if name in SERVICES:
            key = self.transport.key(self.side, f"telemetry/{name}")
            self.telemetry = TelemetryWriter(name, self.transport.publisher(key).put)

    def install_signal_handlers(self) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: self.stop.set())

    def publisher(self, side: str, stream: str) -> StreamPublisher:
        return StreamPublisher(self.transport.publisher(self.transport.key(side, stream)),
                               self.sender_id)

    def inbox(self, side: str, stream: str, expected_type, *, fifo: bool,
              sender: str | None = None) -> Inbox:
        expected = None if sender is None else f"{self.config.cell}/{sender}"
        channel = channel_for(self.config, f"{side}/{stream}", self.name)
        inbox = Inbox(expected_type, self.counters, fifo, expected, channel=channel)
        self.transport.subscribe(self.transport.key(side, stream), inbox)
        return inbox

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
            self._token.undeclare()
            self.transport.close()
