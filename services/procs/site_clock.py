"""One epoch for the realtime hardware loops of both sites: tick k is the same instant.

In lockstep the hardware is the clock and the sites advance together by construction. In
realtime each hardware loop runs on its own wall clock, so without an agreement the two
tick counters are offset by however long each process took to start (1.3 s was seen): a
timeline entry written for tick 3500 of the master's messages then falls at the slave's
tick 4800, and the records of the two sites do not line up.

The agreement, on the ``<side>/clock`` stream (:class:`~teleop_wire.SiteClock`):

1. once every service is present, each hardware proposes ``now + lead`` on the wall clock
   (``CLOCK_REALTIME``, which NTP or PTP keeps the same across machines), rounded up to a
   whole period, and publishes it every ``ANNOUNCE_S`` while it waits;
2. the epoch is the later of its own proposal and the peer's (both compute the same);
3. a running hardware announces its epoch with ``started``: a peer that starts late — a
   restart, or a proposal that arrived after the epoch — adopts it and begins at the tick
   that is due now, so the restarted site's rows continue the run's timeline.

Without a peer's word within ``timeout_s`` the loop starts on its own proposal and says so.
The accuracy is that of the two machines' clock sync; on one machine it is exact.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

from teleop_wire import SiteClock

__all__ = ["ANNOUNCE_S", "EpochAgreement", "RealtimeAge", "SiteClockSync", "first_tick"]

log = logging.getLogger(__name__)

#: How often a hardware publishes its proposal (waiting) or its epoch (running).
ANNOUNCE_S = 0.02
ANNOUNCE_NS = round(ANNOUNCE_S * 1e9)
#: The proposal lies this far ahead, so that the peer hears it before it is due.
LEAD_S = 0.5


@dataclass
class EpochAgreement:
    """The pure decision: own proposal + what the peer said → the epoch, or not yet."""

    period_ns: int
    proposal_ns: int
    peer: SiteClock | None = None

    def hear(self, msg: SiteClock) -> None:
        if msg.period_ns != self.period_ns:
            raise ValueError(f"run.rate_hz: the peer hardware runs a period of {msg.period_ns} ns, "
                             f"this one {self.period_ns} ns; both sites need the same rate")
        self.peer = msg

    def epoch(self) -> int | None:
        """The agreed epoch (unix ns), or ``None`` while the peer has not been heard."""
        if self.peer is None:
            return None
        if self.peer.started:
            return self.peer.epoch_unix_ns
        return max(self.proposal_ns, self.peer.epoch_unix_ns)


def first_tick(epoch_ns: int, now_ns: int, period_ns: int) -> int:
    """The first tick whose deadline is not past: 0 before the epoch, else the next one."""
    if now_ns <= epoch_ns:
        return 0
    return -(-(now_ns - epoch_ns) // period_ns)


class SiteClockSync:
    """Publishes this hardware's clock and listens to the other site's (see the module)."""

    def __init__(self, rt, period_ns: int) -> None:
        other = "slave" if rt.side == "master" else "master"
        self.rt = rt
        self.period_ns = period_ns
        self.pub = rt.publisher(rt.side, "clock")
        self.inbox = rt.inbox(other, "clock", SiteClock, fifo=False, sender=f"{other}-hw")
        self.epoch_ns: int | None = None
        self._next_announce = 0.0

    def _put(self, epoch_ns: int, started: bool, tick: int = 0) -> None:
        self.pub.put(SiteClock(**self.pub.header(tick), epoch_unix_ns=epoch_ns,
                               period_ns=self.period_ns, started=started))

    def agree(self, timeout_s: float, lead_s: float = LEAD_S) -> int:
        """Block until the epoch is agreed (or ``timeout_s`` passed); the epoch, unix ns."""
        now = time.time_ns()
        proposal = -(-(now + round(lead_s * 1e9)) // self.period_ns) * self.period_ns
        agreement = EpochAgreement(self.period_ns, proposal)
        started = time.monotonic()
        deadline = started + timeout_s
        next_put, puts = started, 0
        while not self.rt.stop.is_set():
            item = self.inbox.take()
            if item is not None:
                agreement.hear(item[1])
            epoch = agreement.epoch()
            # Stop announcing just before the epoch: the pacer sleeps the rest of the way.
            if epoch is not None and (agreement.peer.started
                                      or time.time_ns() >= epoch - 2 * ANNOUNCE_NS):
                break
            if epoch is None and time.monotonic() > deadline:
                log.warning("%s: no clock from the other site's hardware within %.1f s; "
                            "starting on this site's own epoch", self.rt.name, timeout_s)
                epoch = proposal
                break
            now = time.monotonic()
            if now >= next_put:  # every ANNOUNCE_S, however often the other site's come
                self._put(proposal, started=False)
                next_put, puts = now + ANNOUNCE_S, puts + 1
            self.inbox.wait(max(0.0, next_put - time.monotonic()))
        #: How often this site announced while agreeing (docs/protocol.md: 50 Hz).
        self.startup_rate_hz = puts / max(time.monotonic() - started, ANNOUNCE_S)
        self.epoch_ns = epoch if epoch is not None else proposal
        return self.epoch_ns

    def announce(self, tick: int) -> None:
        """From the running loop: the epoch with ``started``, every ``ANNOUNCE_S`` or so."""
        now = time.monotonic()
        if now >= self._next_announce and self.epoch_ns is not None:
            self._put(self.epoch_ns, started=True, tick=tick)
            self._next_announce = now + ANNOUNCE_S * 5

    def to_monotonic_ns(self, unix_ns: int) -> int:
        """A wall-clock instant on this process's monotonic clock (the pacer's)."""
        return unix_ns - (time.time_ns() - time.monotonic_ns())


class RealtimeAge:
    """The age the realtime watchdog judges, in ticks.

    The sites' ticks share one epoch, announced by this site's hardware on
    ``<side>/clock`` (a controller reads it with ``inbox``): the age of a pose is the tick
    due now on that epoch minus the pose's tick — network delay included, as in lockstep,
    and not made fresher by a loop running behind. It is at least the time since the pose
    arrived, so silence is caught on this clock alone even if the machines' clocks
    disagree. Until the hardware announces the epoch it runs on (``started``; its earlier
    messages are proposals), the joint state's tick stands in for the tick due now.
    """

    def __init__(self, inbox, period_ns: int) -> None:
        self.inbox, self.period_ns = inbox, period_ns
        self.epoch_ns: int | None = None

    def __call__(self, tick: int, sent_tick: int, rx_ns: int) -> int:
        if self.epoch_ns is None:  # the epoch never changes (a restarted hw adopts it)
            item = self.inbox.take()
            if item is not None and item[1].started:  # not a proposal: the agreed epoch
                self.epoch_ns = item[1].epoch_unix_ns
        now = tick
        if self.epoch_ns is not None:
            now = max(tick, (time.time_ns() - self.epoch_ns) // self.period_ns)
        since_rx = (time.monotonic_ns() - rx_ns) // self.period_ns
        return int(max(now - sent_tick, since_rx))
