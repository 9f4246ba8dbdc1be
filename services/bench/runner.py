"""``run_all``: run the selected benchmarks and gather their entries with the machine's.

Groups run in a fixed order (cheap first; ``zenoh`` before ``e2e``, whose target is derived
from the raw Zenoh round trip of the same run; the runs of whole cells last).
Each group is one module of this package with a ``bench(quick, context)`` function; to add
one, register it in :data:`GROUPS` with the entries it returns. ``only`` names groups or entries
(``"tick"`` or ``"tick_slave"``: an entry selects its whole group). A group that raises is
reported as an entry with ``"error"`` and ``met: false``; the others still run.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable

from services.bench import (
    cells,
    codec,
    e2e,
    floor,
    lockstep,
    realtime,
    recorder,
    recorder_loops,
    reference,
    security,
    sim,
    tick,
    zenoh_raw,
)
from services.bench.result import machine_info

__all__ = ["ENTRIES", "GROUPS", "resolve", "run_all"]

#: Group name → (bench function, the entries it produces).
GROUPS: dict[str, tuple[Callable[[bool, dict], dict[str, dict]], tuple[str, ...]]] = {
    "tick": (tick.bench, ("tick_master", "tick_slave")),
    "reference": (reference.bench, ("reference_loop",)),
    "codec": (codec.bench, ("codec",)),
    "sim": (sim.bench, ("sim_site_ticks",)),
    "zenoh": (zenoh_raw.bench, ("zenoh_raw_rtt",)),
    "e2e": (e2e.bench, ("e2e_network_hop", "e2e_slave_compute")),
    "security": (security.bench, ("security_session_open", "security_rtt_overhead")),
    "recorder": (recorder.bench, ("recorder_log_rows", "recorder_throughput")),
    "floor": (floor.bench, ("transport_floor_cores",)),
    "lockstep": (lockstep.bench, ("lockstep_cell",)),
    "realtime": (realtime.bench, ("realtime_period_error", "realtime_deadline_misses",
                                   "realtime_cell_cpu_cores", "realtime_pose_to_torque")),
    "recorder_loops": (recorder_loops.bench, ("recorder_loop_p99_ratio",)),
    "cells": (cells.bench, ("cells_cpu_per_tick", "cells_router_cpu")),
}
ENTRIES = {name: group for group, (_, names) in GROUPS.items() for name in names}


def resolve(only: list[str] | None) -> list[str]:
    """The groups to run, in run order; ``only`` items may be comma-separated."""
    if not only:
        return list(GROUPS)
    wanted = set()
    for item in only:
        for name in filter(None, (part.strip() for part in item.split(","))):
            if name in GROUPS:
                wanted.add(name)
            elif name in ENTRIES:
                wanted.add(ENTRIES[name])
            else:
                known = ", ".join(dict.fromkeys([*GROUPS, *ENTRIES]))
                raise ValueError(f"only: unknown benchmark {name!r}; known: {known}")
    return [g for g in GROUPS if g in wanted]


def _command(group: str, quick: bool) -> str:
    return f"teleop bench{' --quick' if quick else ''} --only {group}"


def _error_entry(group: str, quick: bool, exc: BaseException) -> dict:
    return {"figures": {}, "figure": None, "target": None, "unit": None, "kind": None,
            "ratio": None, "met": False, "command": _command(group, quick),
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(limit=5)}


def run_all(quick: bool = False, only: list[str] | None = None,
            progress: Callable[[str], None] | None = None) -> dict:
    """Run the benchmarks; ``{"machine", "run", "benchmarks": {name: entry}}``.

    Each entry: ``figures`` (medians, p99 where relevant), ``figure`` (the key compared with
    the target), ``target``, ``unit``, ``kind`` (``max``/``min``), ``ratio`` (≤ 1 means
    met), ``met``, ``command``. ``progress(group)`` is called before each group.
    """
    groups = resolve(only)
    context: dict = {}
    benchmarks: dict[str, dict] = {}
    elapsed: dict[str, float] = {}
    started = time.time()
    for group in groups:
        fn, names = GROUPS[group]
        if progress is not None:
            progress(group)
        t0 = time.perf_counter()
        try:
            entries = fn(quick, context)
        except Exception as exc:  # report it, run the others
            entries = {name: _error_entry(group, quick, exc) for name in names}
        for entry in entries.values():
            entry["command"] = _command(group, quick)
        benchmarks.update(entries)
        elapsed[group] = round(time.perf_counter() - t0, 2)
    return {
        "machine": machine_info(),
        "run": {"quick": quick, "groups": groups, "elapsed_s": elapsed,
                "started_unix": round(started, 1)},
        "benchmarks": benchmarks,
    }
