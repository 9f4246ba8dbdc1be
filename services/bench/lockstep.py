"""Speed of the lockstep cell (``teleop demo``: four processes, ``--clock sim``), as a
multiple of real time.

:func:`services.orchestrator.run_cell` runs the demo motion (quick: its first 3000 ticks)
in lockstep, without a recorder. Simulated time is ``ticks × control period``; the wall time
is the slowest service's loop, from its first tick to its end (``loop_wall_s`` of its final
statistics: start-up excluded). Target: at least 1× real time, so that a user watching the
live viewer sees real speed. ``realtime_multiple_with_startup`` divides by the whole run
instead (process start-up and the kernels' load included).

A lockstep tick is a serial chain: the hardware's joint state to its controller, the
controller's torque back (the site link: docs/transport.md), with the node and the physics
in between; the per-service period medians are listed beside the figure.
"""

from __future__ import annotations

import uuid

from services.bench.result import entry
from teleop_config.cell import load_config
from teleop_config.names import SERVICES

__all__ = ["TARGET_X", "bench", "measure"]

TARGET_X = 1.0
QUICK_TICKS = 3000


def measure(max_ticks: int | None, **overrides) -> dict[str, float | int | bool]:
    """One lockstep run of the cell; its figures (see the module docstring)."""
    from services.orchestrator import run_cell

    cfg = load_config(None, {"run.clock": "sim", "run.max_ticks": max_ticks,
                             "transport.prefix": f"bench{uuid.uuid4().hex[:10]}",
                             **overrides})
    run = run_cell(cfg)
    sim_s = run.records.n / cfg.run.rate_hz
    figures: dict[str, float | int | bool] = {"run_ok": run.ok, "ticks": run.records.n,
                                              "sim_s": sim_s, "wall_s": run.wall_s}
    slowest = 0.0
    for name in SERVICES:
        loop = (run.finals.get(name) or {}).get("loop") or {}
        wall = loop.get("loop_wall_s") or float("nan")
        slowest = max(slowest, wall) if wall == wall else float("nan")
        figures[f"{name}.period_p50_us"] = loop.get("period_p50_us", float("nan"))
        figures[f"{name}.cpu_us_per_tick"] = (
            1e6 * loop["loop_cpu_s"] / max(loop.get("ticks", 0), 1)
            if "loop_cpu_s" in loop else float("nan"))
    figures["loop_wall_s"] = slowest
    figures["realtime_multiple"] = sim_s / slowest if slowest > 0 else float("nan")
    figures["realtime_multiple_with_startup"] = sim_s / run.wall_s
    return figures


def bench(quick: bool, context: dict) -> dict[str, dict]:
    """``{"lockstep_cell": entry}`` for :func:`services.bench.run_all`."""
    figures = measure(QUICK_TICKS if quick else None)
    return {"lockstep_cell": entry(
        figures, "realtime_multiple", TARGET_X, "× real time",
        "teleop bench" + (" --quick" if quick else "") + " --only lockstep", kind="min",
        note="4 processes, lockstep, demo motion" + (", first 3000 ticks" if quick else "")
        + "; the slowest loop's wall time, start-up excluded")}
