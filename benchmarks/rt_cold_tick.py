"""How much a hardware tick costs after the CPU was idle, with and without cpu_dma_latency.

    python benchmarks/rt_cold_tick.py [--ticks 1500] [--dma]

Times ``read()`` + ``apply(0)`` of the master-hw node (pybullet, hand model) back to back
("warm") and after a 1 ms sleep ("sleep1ms"), in one process with nothing else running.
``--dma`` holds /dev/cpu_dma_latency at 0 µs first (idle CPUs poll instead of halting),
as the realtime services do (services/procs/realtime.py).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from services.config import load_config
from services.nodes import build
from services.procs.realtime import hold_cpu_dma_latency


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--ticks", type=int, default=1500)
    parser.add_argument("--dma", action="store_true")
    opts = parser.parse_args()
    fd = hold_cpu_dma_latency(0) if opts.dma else None
    node = build.build_master_arm(load_config(None, {}))
    tau = np.zeros(node.arm.dof)
    for mode, before in (("warm", None), ("sleep1ms", lambda: time.sleep(0.001))):
        ts = []
        for _ in range(opts.ticks):
            if before:
                before()
            t0 = time.perf_counter_ns()
            node.read()
            node.apply(tau)
            ts.append(time.perf_counter_ns() - t0)
        print(f"dma={'held' if fd is not None else 'no'} {mode:9s} read+apply p50 "
              f"{np.median(ts) / 1e3:6.1f} µs  p90 {np.percentile(ts, 90) / 1e3:6.1f} µs")


if __name__ == "__main__":
    main()
