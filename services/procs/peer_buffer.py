"""``PeerBuffer``: a controller's received peer poses, taken by tick (lockstep: the newest
visible one of tick ≤ k − d; realtime: the newest).

Shared by the controller service (:mod:`services.procs.control`) and the one-process loop's
wire links (:mod:`services.pose_links`), so that both take a faulted stream's poses by the
same rule.
"""

from __future__ import annotations

from services.faults.channel import LOST

__all__ = ["PeerBuffer"]


class PeerBuffer:
    """Received peer poses by tick; ``at(tick)`` is the newest one of tick ≤ ``tick``.

    ``newest_tick`` is the newest tick received (−1 before any: at start-up both sides are
    in step). A controller waits for the pose of tick T only while the peer is in step
    (``newest_tick ≥ T − 1``): after a gap (a dead or restarted peer) it proceeds, and it
    waits again as soon as the peer's poses catch up.
    """

    def __init__(self, inbox, counters=None, max_age_ticks: int | None = None) -> None:
        self.inbox = inbox
        self._pending: list = []
        self.latest = None  # (rx_ns, msg)
        self.newest_tick = -1
        self.lagging = False
        self.counters = counters
        self.max_age_ticks = max_age_ticks
        self.now_tick = 0

    def pull(self) -> None:
        """Take what arrived; in lockstep a pose already older than the watchdog's limit
        when it arrives is dropped and counted as ``stale`` (it could only mislead)."""
        for item in self.inbox.drain():
            tick = item[1].tick
            if self.max_age_ticks is not None and self.now_tick - tick > self.max_age_ticks:
                if self.counters is not None:
                    self.counters.add("stale")
                continue
            self.newest_tick = max(self.newest_tick, tick)
            self.lagging = False
            if item[2] < LOST:  # a lost message (never visible) only tells that the peer moved on
                self._pending.append(item)

    def at(self, tick: int):
        """Newest sample visible at ``tick``: its tick plus its channel delay ≤ ``tick``."""
        keep = []
        for item in self._pending:
            if item[1].tick + item[2] <= tick:
                if self.latest is None or item[1].tick >= self.latest[1].tick:
                    self.latest = item
            else:
                keep.append(item)
        self._pending = keep
        return self.latest

    def has(self, tick: int) -> bool:
        """Something of tick ≥ ``tick`` arrived (delivered, delayed or lost)."""
        return self.newest_tick >= tick
