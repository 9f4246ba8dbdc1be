"""Loop timing: the realtime pacer and per-tick period/compute statistics."""

from __future__ import annotations

import resource
import time

import numpy as np

__all__ = ["LoopStats", "Pacer"]

#: Sleep until this long before a deadline, then spin. Zero (sleep only) by default: on the
#: 2-core reference machine a 150 µs spin cost ~0.09 core per loop and made the p99 period
#: error worse (535-570 µs against 300-340 µs sleeping; docs/performance.md).
SPIN_NS = 0


class Pacer:
    """Wall-clock deadlines every ``period_ns``; ``wait()`` returns at the next deadline."""

    def __init__(self, period_ns: int) -> None:
        self.period_ns = period_ns
        self._next = time.monotonic_ns() + period_ns

    def wait(self) -> None:
        target = self._next
        now = time.monotonic_ns()
        if target - now > SPIN_NS:
            time.sleep((target - now - SPIN_NS) / 1e9)
        while time.monotonic_ns() < target:
            pass
        self._next = target + self.period_ns
        now = time.monotonic_ns()
        if now > self._next:  # overran a whole period: do not try to catch up in a burst
            self._next = now + self.period_ns


class LoopStats:
    """Period (start to start) and compute time of every tick; summary in µs."""

    def __init__(self, deadline_ns: int | None = None) -> None:
        self.deadline_ns = deadline_ns
        self.periods: list[int] = []
        self.computes: list[int] = []
        self._last_start: int | None = None
        self._start = 0

    def begin(self) -> None:
        self._start = time.monotonic_ns()
        if self._last_start is not None:
            self.periods.append(self._start - self._last_start)
        self._last_start = self._start

    def end(self) -> None:
        self.computes.append(time.monotonic_ns() - self._start)

    def last(self) -> tuple[int, int]:
        """(period, compute) of the tick just ended, ns (period 0 on the first tick)."""
        period = self.periods[-1] if self.periods else 0
        return period, self.computes[-1]

    def summary(self) -> dict:
        c = np.asarray(self.computes, dtype=float) / 1e3
        p = np.asarray(self.periods, dtype=float) / 1e3
        misses = None
        error_p99 = None
        if self.deadline_ns is not None and p.size:
            misses = int(np.sum(p > self.deadline_ns * 1.5 / 1e3))
            error_p99 = float(np.percentile(np.abs(p - self.deadline_ns / 1e3), 99))
        usage = resource.getrusage(resource.RUSAGE_SELF)
        cpu_s = usage.ru_utime + usage.ru_stime
        return {
            "period_error_p99_us": error_p99,
            "cpu_s": cpu_s,
            "ticks": int(c.size),
            "period_p50_us": float(np.percentile(p, 50)) if p.size else None,
            "period_p99_us": float(np.percentile(p, 99)) if p.size else None,
            "compute_p50_us": float(np.percentile(c, 50)) if c.size else None,
            "compute_p99_us": float(np.percentile(c, 99)) if c.size else None,
            "deadline_misses": misses,
        }
