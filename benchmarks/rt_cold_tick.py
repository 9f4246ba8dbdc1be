"""Is a tick slower when the loop sleeps between ticks? (It is, on this machine.)

Times one real node tick ``--ticks`` times in three ways: back-to-back, after busy-waiting
``--gap`` seconds, and after sleeping ``--gap`` seconds (``time.sleep``; what every service
loop does between ticks). Repeated ``--reps`` times, interleaved; prints the median and
p99 of each. ``--node slave`` (default): the slave controller node step
(``services.nodes.build.build_slave_control``, the slave at its home configuration, engaged
on a fixed master pose); ``--node master-hw``: the master hardware node's ``read()`` +
``apply(0)`` (pybullet, hand model). ``--dma`` first holds /dev/cpu_dma_latency at 0 µs
(idle CPUs poll instead of halting), as the realtime services do.

    /work/venv/bin/python benchmarks/rt_cold_tick.py [--ticks 2000] [--gap 0.0008]
        [--node slave|master-hw] [--dma]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from services.config import load_config
from services.nodes import build
from services.nodes.samples import PoseSample
from services.procs.realtime import hold_cpu_dma_latency
from sim_hw.slave_site import SLAVE_HOME_Q
from teleop_core.messages import SafetyState


def _slave_tick():
    node = build.build_slave_control(load_config())
    q = np.array(SLAVE_HOME_Q, dtype=float)
    qd, w = np.zeros(7), np.zeros(6)
    pose = node.controller.own_state(q, qd)[1]

    def tick(k: int) -> None:
        node.step(k, q, qd, w, PoseSample(k - 1, pose, w, SafetyState.ENGAGED))
    return tick, node.dynamics.close


def _master_hw_tick():
    node = build.build_master_arm(load_config())
    tau = np.zeros(node.arm.dof)

    def tick(k: int) -> None:
        node.read()
        node.apply(tau)
    return tick, node.arm.close


def measure(ticks: int, gap_s: float, reps: int, node: str = "slave") -> dict[str, dict]:
    step, close = _master_hw_tick() if node == "master-hw" else _slave_tick()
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
                step(k)
                if i >= 100:  # the first ones engage and ramp up
                    values.append((clock() - t0) / 1e3)
    close()
    return {mode: {"median_us": float(np.median(v)), "p99_us": float(np.percentile(v, 99))}
            for mode, v in samples.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=2000)
    parser.add_argument("--gap", type=float, default=0.0008)
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--node", choices=("slave", "master-hw"), default="slave")
    parser.add_argument("--dma", action="store_true", help="hold cpu_dma_latency at 0 first")
    args = parser.parse_args()
    fd = hold_cpu_dma_latency(0) if args.dma else None
    res = measure(args.ticks, args.gap, args.reps, args.node)
    if args.json:
        print(json.dumps(res, indent=2))
        return
    what = "slave node step" if args.node == "slave" else "master-hw read + apply"
    dma = "held" if fd is not None else "not held"
    print(f"{what}, {args.reps} x {args.ticks} ticks per mode, gap {args.gap * 1e3} ms, "
          f"cpu_dma_latency {dma}:")
    for mode, r in res.items():
        print(f"  {mode:13s} median {r['median_us']:6.1f} µs   p99 {r['p99_us']:6.1f} µs")


if __name__ == "__main__":
    main()
