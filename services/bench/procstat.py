"""CPU time of processes and of their threads, from ``/proc`` (Linux), for the realtime
benchmark (``realtime``).

Thread names are the kernel's ``comm`` (Zenoh's runtime names its threads ``app-0``,
``net-0``, ``rx-0``, ``tx-0``, ``acc-0``, ...; Python's main thread is the interpreter name).
The main thread (thread id = process id) is reported as ``main``; in Python < 3.14 other
Python threads keep the interpreter's name (``python``), which is how Zenoh's Python
callback thread shows up. Threads of the same name are summed. Resolution: one clock tick
(10 ms at ``CLK_TCK`` 100), so sample over seconds.
"""

from __future__ import annotations

import os
import re
from collections import defaultdict

__all__ = ["CLK_TCK", "CpuSampler", "process_cpu_s", "thread_cpu_s"]

CLK_TCK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
_DIGITS = re.compile(r"\d+$")


def _stat_cpu_s(path: str) -> float:
    with open(path) as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK  # utime, stime


def process_cpu_s(pid: int) -> float:
    """User + system CPU seconds of ``pid`` so far (all its threads)."""
    return _stat_cpu_s(f"/proc/{pid}/stat")


def thread_cpu_s(pid: int, merge_digits: bool = True) -> dict[str, float]:
    """CPU seconds per thread name of ``pid`` (``rx-0``, ``rx-1`` → ``rx-*`` if
    ``merge_digits``); threads that exit between listing and reading are skipped."""
    out: dict[str, float] = defaultdict(float)
    base = f"/proc/{pid}/task"
    for tid in os.listdir(base):
        try:
            with open(f"{base}/{tid}/comm") as f:
                name = f.read().strip()
            cpu = _stat_cpu_s(f"{base}/{tid}/stat")
        except (FileNotFoundError, ProcessLookupError):
            continue
        if int(tid) == pid:
            name = "main"
        elif merge_digits:
            name = _DIGITS.sub("*", name)
        out[name] += cpu
    return dict(out)


class CpuSampler:
    """Per-thread CPU of a set of processes between two instants: ``start()``, ``stop()``,
    then :meth:`cores` (CPU seconds per wall second, per process and thread name)."""

    def __init__(self, pids: dict[str, int]) -> None:
        self.pids = pids
        self._t0: float | None = None
        self._a: dict[str, dict[str, float]] = {}
        self._b: dict[str, dict[str, float]] = {}
        self.wall_s = 0.0

    def _sample(self) -> dict[str, dict[str, float]]:
        out = {}
        for name, pid in self.pids.items():
            try:
                out[name] = thread_cpu_s(pid)
            except FileNotFoundError:
                out[name] = {}
        return out

    def start(self) -> None:
        import time

        self._t0 = time.monotonic()
        self._a = self._sample()

    def stop(self) -> None:
        import time

        self._b = self._sample()
        self.wall_s = time.monotonic() - (self._t0 or time.monotonic())

    def cores(self) -> dict[str, dict[str, float]]:
        """``{process: {"total": cores, thread: cores, ...}}`` over the sampled interval."""
        out = {}
        for name in self.pids:
            a, b = self._a.get(name, {}), self._b.get(name, {})
            threads = {t: (b[t] - a.get(t, 0.0)) / self.wall_s for t in b}
            threads = {t: round(c, 3) for t, c in sorted(threads.items(), key=lambda x: -x[1])
                       if c > 0}
            out[name] = {"total": round(sum(threads.values()), 3), **threads}
        return out
