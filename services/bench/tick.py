"""Cost of one control tick: FK + Jacobian + control law of each side, with the real nodes.

Inputs are those of a real run: the one-process reference loop
(:func:`services.local.run_reference`) runs the demo motion once and records every tick's
joint states and the peer samples each controller saw; fresh nodes built by the same
factories (:mod:`services.nodes.build`, default configuration) then replay those inputs tick by
tick, and each call is timed alone with ``time.perf_counter_ns`` (a call takes tens of µs,
far above the clock's resolution). Per side:

- ``controller``: ``MasterController.step`` / ``SlaveController.step`` — FK and Jacobian
  (``ChainModel.compute``), the mapping, the coupling error (eq. 15), the law (eq. 36a / 36b,
  + preload on the master, + τ_red of eq. 28 on the slave), the limits. This is the figure
  compared with the target (master ≤ 50 µs, slave ≤ 100 µs median).
- ``node``: the node's ``step`` — the safety machine, (re-)indexing, the controller and, on
  the slave, the gravity model call (what a service's loop runs per tick).
- ``fk_jacobian``: ``ChainModel.compute(q)`` alone; ``gravity`` (slave): one
  ``GravityModel.torque(q)`` call (pybullet inverse dynamics).

The replay reproduces the reference's torques bit for bit (checked: ``replay_exact``).
"""

from __future__ import annotations

import time

import numpy as np

from services.bench.result import entry, percentiles_us
from services.local import run_reference
from services.nodes import build
from teleop_config.cell import load_config
from teleop_core.safety.states import SafetyState

__all__ = ["MASTER_TARGET_US", "SLAVE_TARGET_US", "bench", "measure"]

MASTER_TARGET_US = 50.0
SLAVE_TARGET_US = 100.0
_COUPLED = (SafetyState.ENGAGED, SafetyState.FADE)


def _record(config):
    """The reference run's records and the peer sample each side saw at every tick."""
    poses_m, poses_s = [], []

    def on_tick(k, out_m, out_s):
        poses_m.append(out_m.pose_out)
        poses_s.append(out_s.pose_out)

    run = run_reference(config, on_tick=on_tick)
    return run.records, poses_m, poses_s


def measure(config) -> dict[str, dict[str, list[int]] | bool | int]:
    """Per-call nanoseconds of every timed call (see the module docstring)."""
    if config.run.delay_ticks != 1:
        raise ValueError("run.delay_ticks: the replay assumes the default delay of 1 tick")
    rec, poses_m, poses_s = _record(config)
    a = rec.arrays
    master, slave = build.build_master_control(config), build.build_slave_control(config)
    ns: dict[str, list[int]] = {k: [] for k in (
        "master_node", "master_controller", "master_fk_jacobian",
        "slave_node", "slave_controller", "slave_fk_jacobian", "slave_gravity")}
    clock = time.perf_counter_ns
    exact = True
    for k in range(rec.n):
        peer_m = poses_s[k - 1] if k > 0 else None
        peer_s = poses_m[k - 1] if k > 0 else None
        q, qd = a["q_m"][k], a["qd_m"][k]
        t0 = clock()
        out = master.step(k, q, qd, peer_m)
        t1 = clock()
        coupled = peer_m is not None and out.decision.state in _COUPLED
        master.controller.step(q, qd, peer_m.pose if coupled else None,
                               gain_scale=out.decision.gain_scale)
        t2 = clock()
        master.controller.model.compute(q)
        t3 = clock()
        ns["master_node"].append(t1 - t0)
        ns["master_controller"].append(t2 - t1)
        ns["master_fk_jacobian"].append(t3 - t2)
        exact &= bool(np.array_equal(out.tau, a["tau_m"][k]))

        q, qd = a["q_s"][k], a["qd_s"][k]
        t0 = clock()
        out = slave.step(k, q, qd, a["wrench_s"][k], peer_s)
        t1 = clock()
        tau_grav = slave.dynamics.torque(q)
        t2 = clock()
        slave.controller.step(q, qd, None if peer_s is None else peer_s.pose, tau_grav,
                              out.decision.gain_scale)
        t3 = clock()
        slave.controller.model.compute(q)
        t4 = clock()
        ns["slave_node"].append(t1 - t0)
        ns["slave_gravity"].append(t2 - t1)
        ns["slave_controller"].append(t3 - t2)
        ns["slave_fk_jacobian"].append(t4 - t3)
        exact &= bool(np.array_equal(out.tau, a["tau_s"][k]))
    slave.dynamics.close()
    return {"ns": ns, "replay_exact": exact, "ticks": rec.n}


def bench(quick: bool, context: dict) -> dict[str, dict]:
    """``{"tick_master": entry, "tick_slave": entry}`` for :func:`services.bench.run_all`."""
    overrides = {"run.max_ticks": 2000} if quick else {}
    res = measure(load_config(None, overrides))
    out = {}
    for side, target in (("master", MASTER_TARGET_US), ("slave", SLAVE_TARGET_US)):
        figures: dict[str, float | int | bool] = {"ticks": res["ticks"],
                                                  "replay_exact": res["replay_exact"]}
        for name, values in res["ns"].items():
            if name.startswith(side):
                stats = percentiles_us(values)
                short = name[len(side) + 1:]
                figures[f"{short}_median_us"] = stats["median_us"]
                figures[f"{short}_p99_us"] = stats["p99_us"]
        out[f"tick_{side}"] = entry(
            figures, "controller_median_us", target, "µs", "teleop bench --only tick",
            note="controller = FK + Jacobian + law + limits; node adds the safety machine"
                 + (" and the gravity model call" if side == "slave" else "")
                 + "; inputs replayed from the demo motion",
        )
    return out
