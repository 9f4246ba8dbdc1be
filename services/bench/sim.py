"""Cost of one control tick of each simulated site (pybullet), ``teleop bench --only sim``.

Times ``step()`` + ``read()`` of the hardware simulations of :mod:`sim_hw` with
``time.perf_counter`` over ``steps`` ticks (2000; quick: 500), median and p99 in µs:
the master alone, the master with the operator's hand engaged (per-physics-step Jacobian
and hand model, eq. 48), the slave holding itself with the gravity model in free space and
pressing on the wall, and one call each of the gravity model and the slave's Jacobian.

Target: both sites' ticks in their dearest state (hand engaged, pressing on the wall)
together ≤ 500 µs, half of the 1 kHz period, so that both fit one period with room for the
controllers. Formerly ``python -m sim_hw.bench``.
"""

from __future__ import annotations

import time

import numpy as np

from services.bench.result import entry
from sim_hw.gravity import GravityModel
from sim_hw.master_site import KraftMasterSim
from sim_hw.slave_site import IiwaSlaveSim

__all__ = ["BOTH_SITES_TARGET_US", "bench", "measure"]

BOTH_SITES_TARGET_US = 500.0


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


def measure(steps: int = 2000) -> dict[str, tuple[float, float]]:
    """``{name: (median µs, p99 µs)}`` of every timed call (see the module docstring)."""
    out = {}
    with KraftMasterSim() as master:
        tick = lambda: (master.step(), master.read())  # noqa: E731
        out["master_hand_off"] = _time(tick, steps)
        p, e = master.tool_pose()
        master.set_hand_target(p + np.array([0.01, 0.0, 0.0]), e)
        out["master_hand_engaged"] = _time(tick, steps)
    gravity = GravityModel.for_slave()
    with IiwaSlaveSim() as slave:
        push = np.zeros(6)

        def command():
            s = slave.read()
            slave.write(gravity.torque(s.q) + slave.jacobian(s.q).T @ push - 1.0 * s.qd)

        tick = lambda: (slave.step(), slave.read())  # noqa: E731
        out["slave_free_space"] = _time(tick, steps, command)
        q = slave.read().q
        out["slave_gravity_torque"] = _time(lambda: gravity.torque(q), steps)
        out["slave_jacobian"] = _time(lambda: slave.jacobian(q), steps)
        slave.reset()
        push[0] = 30.0
        for _ in range(600):
            command()
            slave.step()
        if abs(slave.read().wrench[0]) < 1.0:
            raise RuntimeError("the slave did not reach the wall")
        out["slave_on_wall"] = _time(tick, steps, command)
    gravity.close()
    return out


def bench(quick: bool, context: dict) -> dict[str, dict]:
    """``{"sim_site_ticks": entry}`` for :func:`services.bench.run_all`."""
    steps = 500 if quick else 2000
    res = measure(steps)
    figures: dict[str, float | int] = {"steps": steps}
    for name, (median, p99) in res.items():
        figures[f"{name}_median_us"] = median
        figures[f"{name}_p99_us"] = p99
    figures["both_sites_median_us"] = (res["master_hand_engaged"][0]
                                       + res["slave_on_wall"][0])
    return {"sim_site_ticks": entry(
        figures, "both_sites_median_us", BOTH_SITES_TARGET_US, "µs", "teleop bench --only sim",
        note="step()+read() of the simulated arms; both_sites = master with the hand engaged "
             "+ slave pressing on the wall (medians); gravity and jacobian: one call each",
    )}
