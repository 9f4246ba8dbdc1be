"""Speed of the one-process lockstep reference loop, as a multiple of real time.

:func:`services.local.run_reference` runs the demo motion (all four nodes, both pybullet
worlds, no transport); simulated time is ``ticks × control period`` and the wall time is
the loop's own (construction of the worlds excluded). Target: at least 5× real time.
Quick: the first 2000 ticks of the demo; full: the whole motion.

On a shared machine the wall time also counts the time this process waited for a core, so
the CPU time of the loop (``time.process_time`` from the end of tick 0 to the end of the
last tick) is reported too: ``realtime_multiple_cpu`` is what the loop would reach with a
core to itself.
"""

from __future__ import annotations

import time

import numpy as np

from services.bench.result import entry
from services.local import run_reference
from teleop_config.cell import load_config

__all__ = ["TARGET_X", "bench"]

TARGET_X = 5.0


def bench(quick: bool, context: dict) -> dict[str, dict]:
    """``{"reference_loop": entry}`` for :func:`services.bench.run_all`."""
    cfg = load_config(None, {"run.max_ticks": 2000} if quick else {})
    marks: dict[str, float] = {}

    def on_tick(k, out_m, out_s) -> None:
        marks["cpu_last"] = time.process_time()
        marks.setdefault("cpu_first", marks["cpu_last"])
        marks["ticks_after_first"] = k

    run = run_reference(cfg, on_tick=on_tick)
    sim_s = run.records.n / cfg.run.rate_hz
    cpu_s = marks["cpu_last"] - marks["cpu_first"]
    figures: dict[str, float | int] = {
        "ticks": run.records.n,
        "sim_s": sim_s,
        "wall_s": run.wall_s,
        "realtime_multiple": sim_s / run.wall_s,
        "loop_cpu_s": cpu_s,
        "realtime_multiple_cpu": marks["ticks_after_first"] / cfg.run.rate_hz / max(cpu_s, 1e-9),
        "wall_per_tick_us": run.wall_s / run.records.n * 1e6,
    }
    nodes_mean_us = 0.0
    for name, values in run.compute_ns.items():
        figures[f"{name}_node_step_median_us"] = float(np.median(values) / 1e3)
        nodes_mean_us += float(np.mean(values) / 1e3)
    # The rest of a tick: both pybullet worlds (read, apply, physics steps), the operator
    # motion, the delay lines and the records.
    figures["hardware_and_recording_per_tick_us"] = figures["wall_per_tick_us"] - nodes_mean_us
    return {"reference_loop": entry(
        figures, "realtime_multiple", TARGET_X, "× real time", "teleop bench --only reference",
        kind="min", note="demo motion" + (", first 2000 ticks" if quick else ", whole")
        + "; wall-clock figure (realtime_multiple_cpu: per CPU second, unaffected by waiting "
          "for a core)",
    )}
