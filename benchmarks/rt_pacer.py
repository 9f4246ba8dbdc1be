"""CPU cost and accuracy of the realtime pacer (``services.procs.timing.Pacer``) alone.

An empty 1 kHz loop paced by the services' ``Pacer`` for ``--seconds``, once per spin
budget: the default (sleep until ``SPIN_NS`` = 150 µs before the deadline, then spin),
and, for comparison, other values of the module's ``SPIN_NS`` set in this process only
(0 = sleep only). Reports the loop's CPU cores (``getrusage``), the lateness of each
wake-up after its deadline (p50, p99, max) and the p99 |period − 1 ms|. ``--load N`` runs
N busy Python processes beside it (the other loops of a cell compete for the 2 cores).

    /work/venv/bin/python benchmarks/rt_pacer.py [--seconds 3] [--load 0]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

import numpy as np

from services.procs import timing


def _cpu_s() -> float:
    u = resource.getrusage(resource.RUSAGE_SELF)
    return u.ru_utime + u.ru_stime


def measure(spin_ns: int, seconds: float) -> dict:
    timing.SPIN_NS = spin_ns
    n = int(seconds * 1000)
    late, starts = np.empty(n), np.empty(n)
    pacer = timing.Pacer(1_000_000)
    c0, w0 = _cpu_s(), time.monotonic()
    for i in range(n):
        target = pacer.next_deadline_ns
        pacer.wait()
        now = time.monotonic_ns()
        late[i], starts[i] = now - target, now
    cpu, wall = _cpu_s() - c0, time.monotonic() - w0
    period = np.diff(starts) / 1e3
    return {"spin_us": spin_ns / 1e3, "cores": cpu / wall,
            "late_p50_us": float(np.percentile(late, 50) / 1e3),
            "late_p99_us": float(np.percentile(late, 99) / 1e3),
            "late_max_us": float(late.max() / 1e3),
            "period_error_p99_us": float(np.percentile(np.abs(period - 1000.0), 99))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--load", type=int, default=0, help="busy processes beside the loop")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    default = timing.SPIN_NS
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(args.load)]
    try:
        rows = [measure(spin, args.seconds) for spin in (default, 50_000, 0)]
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    print(f"empty 1 kHz loop paced by services.procs.timing.Pacer, {args.load} busy "
          f"process(es) beside it:")
    for r in rows:
        tag = " (default)" if r["spin_us"] == default / 1e3 else ""
        print(f"  spin {r['spin_us']:5.0f} µs{tag:10s} cores {r['cores']:.3f}  late p50 "
              f"{r['late_p50_us']:6.1f} p99 {r['late_p99_us']:7.1f} max {r['late_max_us']:7.0f} "
              f"µs  period error p99 {r['period_error_p99_us']:6.1f} µs")


if __name__ == "__main__":
    main()
