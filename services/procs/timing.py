"""Loop timing: the realtime pacer and per-tick period/compute statistics."""

from __future__ import annotations

import resource
import time

import numpy as np

__all__ = ["RESEND_S", "LoopStats", "Pacer", "StageCpu", "loop_cores"]

#: Lockstep: while waiting, a loop re-sends its last message this often (a fresh seq), so
#: that a message lost on the way (congestion control DROP, a late subscriber at start-up)
#: never stalls the run. Receivers pick messages by tick, so a re-sent one changes nothing.
RESEND_S = 0.05

#: Sleep until this long before a deadline, then spin. Zero (sleep only) by default: a spin
#: costs CPU that the loops of a site share, and it made the period error worse
#: (docs/performance.md, "Realtime settings").
SPIN_NS = 0


class Pacer:
    """Tick ``k`` is due at ``start_ns + k * period_ns`` (monotonic); ``wait()`` sleeps until
    the next tick is due and returns it.

    The ticks stay on the wall-clock timeline (both sites' loops share one epoch:
    services/procs/site_clock.py). A loop up to ``max_behind`` periods late runs the late
    ticks back to back (the simulated world keeps wall time); later than that — the process
    was stopped or starved — it skips to the tick due now and counts the ticks it skipped
    (``skipped``): the world paused, as a frozen process's world does.
    """

    def __init__(self, period_ns: int, start_ns: int | None = None, first_tick: int = 0,
                 max_behind: int = 5) -> None:
        self.period_ns = period_ns
        self.start_ns = time.monotonic_ns() + period_ns if start_ns is None else start_ns
        self.tick = first_tick
        self.max_behind = max_behind
        self.skipped = 0

    @property
    def next_deadline_ns(self) -> int:
        """The deadline of the next tick (monotonic ns)."""
        return self.start_ns + self.tick * self.period_ns

    def wait(self) -> int:
        target = self.next_deadline_ns
        now = time.monotonic_ns()
        if target - now > SPIN_NS:
            time.sleep((target - now - SPIN_NS) / 1e9)
        while time.monotonic_ns() < target:
            pass
        behind = (now - target) // self.period_ns
        if behind > self.max_behind:
            self.tick += behind
            self.skipped += behind
        tick = self.tick
        self.tick += 1
        return tick


#: Ticks at the start of a loop left out of the stage figures (caches, first compiles).
STAGE_WARMUP_TICKS = 100


class StageCpu:
    """The loop thread's CPU per stage of a tick (``time.thread_time_ns``): where a running
    loop's microseconds go, measured inside the cell rather than in process.

    ``mark(i)`` closes stage ``i`` (``names[i]``), which began at the previous mark; a loop
    marks every stage once per tick, in order, the last one at the end of its tick, so the
    first stage also holds the time the thread spent between ticks (its wake-up and any
    wait). Preemption is not counted (thread CPU only); the summary gives each stage's
    median and mean µs per tick after :data:`STAGE_WARMUP_TICKS`.
    """

    def __init__(self, names: tuple[str, ...]) -> None:
        self.names = names
        self._ns: list[list[int]] = [[] for _ in names]
        self._last: int | None = None

    def mark(self, index: int) -> None:
        now = time.thread_time_ns()
        if self._last is not None:
            self._ns[index].append(now - self._last)
        self._last = now

    def summary(self) -> dict[str, dict[str, float]]:
        out: dict[str, dict[str, float]] = {"p50": {}, "mean": {}}
        for name, ns in zip(self.names, self._ns, strict=True):
            x = np.asarray(ns[STAGE_WARMUP_TICKS:], dtype=float) / 1e3
            if x.size:
                out["p50"][name] = round(float(np.median(x)), 1)
                out["mean"][name] = round(float(x.mean()), 1)
        return out


class LoopStats:
    """Period (start to start) and compute time of every tick; summary in µs, with the
    process's CPU (all its threads) and wall time from the first tick to the summary, and
    the loop thread's CPU per stage when the loop marks its stages (``stages``)."""

    def __init__(self, deadline_ns: int | None = None, stages: StageCpu | None = None) -> None:
        self.deadline_ns = deadline_ns
        self.periods: list[int] = []
        self.computes: list[int] = []
        #: Per-stage thread CPU, marked by the loop (None: it does not mark its stages).
        self.stages = stages
        #: Controllers: peer pose stamped → this tick's torque put, ns (see :meth:`latency`).
        self.latencies: list[int] = []
        self._last_start: int | None = None
        self._start = 0
        self._first: tuple[int, float] | None = None  # (monotonic ns, process CPU s) at tick 0

    def begin(self) -> None:
        self._start = time.monotonic_ns()
        if self._last_start is not None:
            self.periods.append(self._start - self._last_start)
        else:
            self._first = (self._start, time.process_time())
        self._last_start = self._start

    def end(self) -> None:
        self.computes.append(time.monotonic_ns() - self._start)

    def latency(self, stamp_ns: int) -> None:
        """Record the time from ``stamp_ns`` (the peer pose's header stamp, the sender's
        monotonic clock) to now: meaningful where sender and receiver share one monotonic
        clock (one host), as in ``teleop bench``."""
        self.latencies.append(time.monotonic_ns() - stamp_ns)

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
        loop = {}
        if self._first is not None:  # the loop alone: all threads, first tick to now
            wall_s = (time.monotonic_ns() - self._first[0]) / 1e9
            loop = {"loop_wall_s": wall_s, "loop_cpu_s": time.process_time() - self._first[1]}
        return {
            "period_error_p99_us": error_p99,
            "cpu_s": cpu_s,
            "ticks": int(c.size),
            "period_p50_us": float(np.percentile(p, 50)) if p.size else None,
            "period_p99_us": float(np.percentile(p, 99)) if p.size else None,
            "compute_p50_us": float(np.percentile(c, 50)) if c.size else None,
            "compute_p99_us": float(np.percentile(c, 99)) if c.size else None,
            "deadline_misses": misses,
            **loop,
            **_latency_summary(self.latencies),
            **({} if self.stages is None else {"stage_cpu_us": self.stages.summary()}),
        }


def loop_cores(loop: dict) -> float | None:
    """A loop's CPU (all its process's threads) per second of wall time, first tick to end
    (``loop_cpu_s / loop_wall_s`` of :meth:`LoopStats.summary`); None where not reported."""
    wall, used = loop.get("loop_wall_s"), loop.get("loop_cpu_s")
    return used / wall if wall and used is not None else None


def _latency_summary(latencies: list[int]) -> dict:
    if not latencies:
        return {}
    lat = np.asarray(latencies, dtype=float) / 1e3
    return {"pose_to_torque_p50_us": float(np.percentile(lat, 50)),
            "pose_to_torque_p99_us": float(np.percentile(lat, 99))}
