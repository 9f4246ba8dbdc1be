"""N cells through one router on this machine, realtime clock: ``teleop bench --only cells``.

For each N the cells run the free-space motion in realtime at ``rate_hz`` (default
``1000 / N``: the same total tick rate for every N), for ``seconds`` of run time. The sites'
control period follows the rate (the config requires it), so a slower rate also means more
physics substeps per tick and a coarser control loop (at 125 Hz the slave's torques saturate:
the gains are tuned for 1 kHz; this measures cost, not control quality). Per point
(:func:`run_point`):

* the hardware loops' period p99 and period-error p99 (µs; the hw loops are the paced ones)
  and their deadline misses (a period longer than 1.5 × the nominal one), from the loops'
  own statistics (``finals[service]["loop"]``);
* CPU per cell (cores: the sum over the cell's four services of each loop's own
  ``loop_cpu_s / loop_wall_s``, all threads, first tick to the end, so that start-up
  (imports, URDF loading) is not counted) and of the router (``/proc/<pid>/stat`` from the
  loops' tick 200 to the first cell process's exit). Until 2026-12-22 the cells' CPU was
  sampled between two telemetry marks, tick 200 and 200 before the end; telemetry arrives
  up to a second behind the loops here, so in 2 s runs the second mark fell after the loops
  had ended (0.01-0.04 core per cell);
* ``cpu_per_tick_us``: CPU microseconds a cell spends per tick (cost vs rate).

Entries: ``cells_cpu_per_tick`` (the mean over the points of a cell's CPU per tick; target
≤ 700 µs, the 0.7 core of ``realtime_cell_cpu_cores`` at 1 kHz) and ``cells_router_cpu``
(the router's CPU at the dearest point; target ≤ 0.2 core). Quick: N = 1, 2 for 2 s each;
full: N = 1, 2, 4, 8 for 6 s. Other sweeps from Python: ``run(cells=..., total_hz=500)``
and :func:`table` (a Markdown table).
"""

from __future__ import annotations

import os
import time
import uuid

import numpy as np

from services.bench.result import entry
from services.deployment.cells import run_cells
from services.deployment.collect import SERVICES_OF_CELL
from teleop_config.cell import load_config

__all__ = ["CPU_PER_TICK_TARGET_US", "ROUTER_TARGET_CORES", "bench", "cpu_seconds", "run",
           "run_point", "table"]

TICKS_HZ = os.sysconf("SC_CLK_TCK")
MARGIN_TICKS = 200
CPU_PER_TICK_TARGET_US = 700.0
ROUTER_TARGET_CORES = 0.2


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of process ``pid`` (None if it is gone)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / TICKS_HZ


class _RouterWindow:
    """The router's CPU from the loops' tick ``MARGIN_TICKS`` (as the cells' telemetry reports
    it) until the first process of a cell exits, i.e. while the loops run."""

    def __init__(self) -> None:
        self.cores: float | None = None

    def __call__(self, procs, collectors) -> None:
        for col in collectors.values():
            if not col.wait_progress("slave-hw", MARGIN_TICKS, 120):
                return
        router = procs["router"].pid
        t0, c0 = time.monotonic(), cpu_seconds(router)
        first = next(p for k, p in procs.items() if k != "router")
        first.popen.wait()
        t1, c1 = time.monotonic(), cpu_seconds(router)
        if c0 is not None and c1 is not None and t1 > t0:
            self.cores = (c1 - c0) / (t1 - t0)


def _loop_cores(finals: dict, service: str) -> float | None:
    """A service's CPU over its loop (all threads, first tick to the end): cores."""
    wall, cpu = _loop(finals, service, "loop_wall_s"), _loop(finals, service, "loop_cpu_s")
    return cpu / wall if wall and cpu is not None else None


def _loop(finals: dict, service: str, key: str):
    return (finals.get(service, {}).get("loop") or {}).get(key)


def run_point(n_cells: int, rate_hz: float, seconds: float = 5.0) -> dict:
    """One benchmark point: ``n_cells`` cells at ``rate_hz`` for ``seconds`` of run."""
    ticks = max(int(rate_hz * seconds), 2 * MARGIN_TICKS + 100)
    period = 1.0 / rate_hz  # the sites' control period must match the rate (config check)
    cfg = load_config(overrides={
        "run.clock": "realtime", "run.rate_hz": float(rate_hz), "run.max_ticks": ticks,
        "run.motion": "free_space", "transport.prefix": f"bench-{uuid.uuid4().hex[:8]}",
        "master_site.physics.control_period_s": period,
        "slave_site.physics.control_period_s": period,
    })
    window = _RouterWindow()
    result = run_cells(cfg, n_cells, monitor=window)
    cpu = {f"{name}/{s}": v for name, c in result.cells.items() for s in SERVICES_OF_CELL
           if (v := _loop_cores(c.finals, s)) is not None}
    complete = len(cpu) == n_cells * len(SERVICES_OF_CELL)
    hw = [(c.finals, s) for c in result.cells.values() for s in ("master-hw", "slave-hw")]
    p99 = [v for f, s in hw if (v := _loop(f, s, "period_p99_us")) is not None]
    err = [v for f, s in hw if (v := _loop(f, s, "period_error_p99_us")) is not None]
    misses = sum(_loop(f, s, "deadline_misses") or 0 for f, s in hw)
    loops = sum(_loop(f, s, "ticks") or 0 for f, s in hw)
    per_cell = [sum(v for k, v in cpu.items() if k.startswith(f"{name}/"))
                for name in result.cells]
    cpu_cell = float(np.mean(per_cell)) if complete else None
    by_service = {s: float(np.mean([v for k, v in cpu.items() if k.endswith(f"/{s}")]))
                  for s in SERVICES_OF_CELL} if complete else {}
    # Ticks every service reported (a realtime controller skips ticks it cannot keep up with).
    done = [min(c.coverage.values()) for c in result.cells.values() if c.coverage]
    return {
        "n_cells": n_cells,
        "rate_hz": float(rate_hz),
        "ticks": ticks,
        "ok": result.finished and all(code == 0 for c in result.cells.values()
                                      for code in c.exit_codes.values()),
        "rows_complete_pct": 100.0 * min(done) if done else None,
        "hw_period_p99_us": max(p99) if p99 else None,
        "hw_period_error_p99_us": max(err) if err else None,
        "deadline_miss_pct": 100.0 * misses / loops if loops else None,
        "cpu_per_cell_cores": cpu_cell,
        "router_cpu_cores": window.cores,
        "total_cpu_cores": (sum(cpu.values()) + window.cores
                            if complete and window.cores is not None else None),
        "cpu_per_tick_us": cpu_cell / rate_hz * 1e6 if cpu_cell is not None else None,
        "cpu_by_service_cores": by_service,
        "wall_s": result.wall_s,
    }


def run(quick: bool = False, cells=None, rate_hz: float | None = None,
        seconds: float | None = None, total_hz: float = 1000.0) -> dict:
    """The benchmark table; ``quick``: N = 1, 2 for 2 s each. Each N runs at ``rate_hz``,
    else at ``total_hz / N`` (the same total tick rate for every N)."""
    cells = cells or ((1, 2) if quick else (1, 2, 4, 8))
    seconds = seconds or (2.0 if quick else 6.0)
    load = os.getloadavg()[0]
    points = [run_point(n, rate_hz or total_hz / n, seconds) for n in cells]
    return {"points": points, "machine": {"cpus": os.cpu_count(), "load_before": load,
                                          "load_after": os.getloadavg()[0]}}


COLUMNS = (("n_cells", "N", "{:d}"), ("rate_hz", "rate Hz", "{:.0f}"),
           ("hw_period_p99_us", "period p99 µs", "{:.0f}"),
           ("hw_period_error_p99_us", "error p99 µs", "{:.0f}"),
           ("deadline_miss_pct", "misses %", "{:.2f}"),
           ("cpu_per_cell_cores", "CPU/cell cores", "{:.2f}"),
           ("cpu_per_tick_us", "CPU/tick µs", "{:.0f}"),
           ("router_cpu_cores", "router cores", "{:.3f}"),
           ("total_cpu_cores", "total cores", "{:.2f}"),
           ("rows_complete_pct", "ticks reported %", "{:.1f}"), ("ok", "exit 0", "{}"))


def table(result: dict) -> str:
    """Markdown table of :func:`run`'s points."""
    head = "| " + " | ".join(c[1] for c in COLUMNS) + " |"
    rule = "|" + "---|" * len(COLUMNS)
    rows = ["| " + " | ".join("-" if p[k] is None else fmt.format(p[k]) for k, _, fmt in COLUMNS)
            + " |" for p in result["points"]]
    return "\n".join([head, rule, *rows])


def _mean(points: list[dict], key: str) -> float:
    values = [p[key] for p in points if p[key] is not None]
    return float(np.mean(values)) if values else float("nan")


def bench(quick: bool, context: dict) -> dict[str, dict]:
    """``{"cells_cpu_per_tick", "cells_router_cpu"}`` for :func:`services.bench.run_all`."""
    result = run(quick)
    machine = result["machine"]
    figures: dict[str, float | int | bool | None] = {"load_before": machine["load_before"],
                                                     "load_after": machine["load_after"]}
    for p in result["points"]:
        tag = f"n{p['n_cells']}_{p['rate_hz']:.0f}hz"
        for key, _, _ in COLUMNS[2:]:
            figures[f"{tag}.{key}"] = p[key]
    routers = [p["router_cpu_cores"] for p in result["points"]
               if p["router_cpu_cores"] is not None]
    figures["mean_cpu_per_tick_us"] = _mean(result["points"], "cpu_per_tick_us")
    figures["max_router_cpu_cores"] = float(max(routers)) if routers else float("nan")
    command = "teleop bench --only cells"
    note = "N cells, free_space in realtime at 1000/N Hz each, all clients of one router"
    return {
        "cells_cpu_per_tick": entry(figures, "mean_cpu_per_tick_us", CPU_PER_TICK_TARGET_US,
                                    "µs", command, note=note),
        "cells_router_cpu": entry(dict(figures), "max_router_cpu_cores", ROUTER_TARGET_CORES,
                                  "cores", command, note=note),
    }
