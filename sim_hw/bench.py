"""Cost of one control tick of each site: ``python -m sim_hw.bench [steps]``.

Times ``step()`` + ``read()`` with ``time.perf_counter`` over ``steps`` ticks (default 2000)
and prints the median and the 99th percentile in µs. Configurations: the master alone, the
master with the operator's hand engaged (per-physics-step Jacobian and hand model), the slave
holding itself with the gravity model in free space and pressing on the wall, and one call of
the gravity model. Wall-clock figures: for documentation only, never asserted in tests.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from sim_hw.gravity import GravityModel
from sim_hw.master_site import KraftMasterSim
from sim_hw.slave_site import IiwaSlaveSim


def _time(fn, steps: int, before=None) -> tuple[float, float]:
    """Median and p99 (µs) of ``fn()``; ``before()`` runs untimed before each call."""
    t = np.empty(steps)
    for k in range(steps):
        if before is not None:
            before()
        t0 = time.perf_counter()
        fn()
        t[k] = time.perf_counter() - t0
    return float(np.median(t) * 1e6), float(np.percentile(t, 99) * 1e6)


def main(steps: int = 2000) -> dict[str, tuple[float, float]]:
    """Run the measurements, print them, return ``{name: (median µs, p99 µs)}``."""
    out = {}
    with KraftMasterSim() as master:
        tick = lambda: (master.step(), master.read())  # noqa: E731
        out["master step+read, hand off"] = _time(tick, steps)
        p, e = master.tool_pose()
        master.set_hand_target(p + np.array([0.01, 0.0, 0.0]), e)
        out["master step+read, hand engaged"] = _time(tick, steps)
    gravity = GravityModel.for_slave()
    with IiwaSlaveSim() as slave:
        push = np.zeros(6)

        def command():
            s = slave.read()
            slave.write(gravity.torque(s.q) + slave.jacobian(s.q).T @ push - 1.0 * s.qd)

        tick = lambda: (slave.step(), slave.read())  # noqa: E731
        out["slave step+read, free space"] = _time(tick, steps, command)
        q = slave.read().q
        out["slave GravityModel.torque(q)"] = _time(lambda: gravity.torque(q), steps)
        out["slave jacobian(q)"] = _time(lambda: slave.jacobian(q), steps)
        slave.reset()
        push[0] = 30.0
        for _ in range(600):
            command()
            slave.step()
        if abs(slave.read().wrench[0]) < 1.0:
            raise RuntimeError("the slave did not reach the wall")
        out["slave step+read, pressing on the wall"] = _time(tick, steps, command)
    gravity.close()
    for name, (med, p99) in out.items():
        print(f"{name:40s} median {med:7.1f} µs   p99 {p99:7.1f} µs")
    return out


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2000)
