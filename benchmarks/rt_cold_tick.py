"""Is a tick slower when the loop sleeps between ticks? (It is, on this machine.)

Times one real slave node step (``services.nodes.build.build_slave_control``, the slave at
its home configuration, engaged on a fixed master pose) ``--ticks`` times in three ways:
back-to-back, after busy-waiting ``--gap`` seconds, and after sleeping ``--gap`` seconds
(``time.sleep``; what every service loop does between ticks). Repeated ``--reps`` times,
interleaved; prints the median and p99 of each.

    /work/venv/bin/python benchmarks/rt_cold_tick.py [--ticks 2000] [--gap 0.0008]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from services.config import load_config
from services.nodes import build
from services.nodes.samples import PoseSample
from sim_hw.slave_site import SLAVE_HOME_Q
from teleop_core.messages import SafetyState


def measure(ticks: int, gap_s: float, reps: int) -> dict[str, dict[str, float]]:
    node = build.build_slave_control(load_config())
    q = np.array(SLAVE_HOME_Q, dtype=float)
    qd, w = np.zeros(7), np.zeros(6)
    pose = node.controller.own_state(q, qd)[1]
    clock = time.perf_counter_ns
    samples: dict[str, list[float]] = {"back_to_back": [], "after_spin": [], "after_sleep": []}
    k = 0
    for _ in range(reps):
        for mode, values in samples.items():
            for i in range(ticks):
                if mode == "after_spin":
                    end = time.perf_counter() + gap_s
                    while time.perf_counter() < end:
                        pass
                elif mode == "after_sleep":
                    time.sleep(gap_s)
                k += 1
                t0 = clock()
                node.step(k, q, qd, w, PoseSample(k - 1, pose, w, SafetyState.ENGAGED))
                if i >= 100:  # the first ones engage and ramp up
                    values.append((clock() - t0) / 1e3)
    node.dynamics.close()
    return {mode: {"median_us": float(np.median(v)), "p99_us": float(np.percentile(v, 99))}
            for mode, v in samples.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=2000)
    parser.add_argument("--gap", type=float, default=0.0008)
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    res = measure(args.ticks, args.gap, args.reps)
    if args.json:
        print(json.dumps(res, indent=2))
        return
    print(f"slave node step, {args.reps} x {args.ticks} ticks per mode, gap {args.gap * 1e3} ms:")
    for mode, r in res.items():
        print(f"  {mode:13s} median {r['median_us']:6.1f} µs   p99 {r['p99_us']:6.1f} µs")


if __name__ == "__main__":
    main()
