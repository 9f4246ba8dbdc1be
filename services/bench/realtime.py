"""Realtime loop jitter: the four services as processes over Zenoh, ``--clock realtime``.

:func:`services.orchestrator.run_cell` runs the demo motion (quick: its first 3000 ticks)
with every loop on the wall clock at 1 kHz; each service reports its loop statistics in
its final telemetry (``finals[service]["loop"]``, :class:`services.procs.timing.LoopStats`):
period (start to start) p50/p99, p99 |period − 1 ms|, deadline misses (a period longer than
1.5 ms), compute time, and the process's CPU seconds (whole life, start-up included).

Targets, per loop and taken over the worst loop: p99 period error ≤ 500 µs, deadline misses
< 0.5 % of the ticks. ``realtime_cell_cpu_cores`` is the CPU the four service processes (all
their threads, Zenoh's included) use per second of wall time over their loops (each
service's CPU from its first tick to its end, start-up left out); target ≤ 0.7 core, with
the per-service figures in µs of CPU per tick, and a ``/proc`` sample between 20 % and 90 %
of the run that splits each service into its main thread and Zenoh's threads.
Nothing here tunes the services; this measures them as configured.
"""

from __future__ import annotations

import uuid

from services.bench.result import entry
from services.procs.realtime import rt_budget
from services.procs.timing import loop_cores
from teleop_config.cell import load_config
from teleop_config.names import SERVICES

__all__ = [
    "CELL_CPU_TARGET_CORES",
    "MISS_TARGET_PCT",
    "PERIOD_ERROR_TARGET_US",
    "POSE_TO_TORQUE_MARGIN_US",
    "bench",
    "loop_figures",
    "measure",
]

PERIOD_ERROR_TARGET_US = 500.0
MISS_TARGET_PCT = 0.5
#: The whole cell (four services and their Zenoh threads) at 1 kHz, in cores.
CELL_CPU_TARGET_CORES = 0.7
#: The whole pose → torque put in the running cell, beyond one period (µs): the slave uses a
#: master pose at its next tick (sampling), then computes and puts its torque.
POSE_TO_TORQUE_MARGIN_US = 150.0
#: The steady-state window of the CPU sample, as fractions of the run's ticks.
CPU_WINDOW = (0.2, 0.9)


def _cpu_sampler(n_ticks: int, out: dict):
    """A ``run_cell`` control hook: per-thread CPU of every service between the ticks of
    :data:`CPU_WINDOW` (waits on the telemetry's progress, never sleeps)."""
    from services.bench.procstat import CpuSampler

    t_from, t_to = (int(f * n_ticks) for f in CPU_WINDOW)

    def control(procs, run) -> None:
        if not run.wait_progress("slave-hw", t_from, 120.0):
            return
        sampler = CpuSampler({name: p.pid for name, p in procs.items() if name in SERVICES})
        sampler.start()
        if run.wait_progress("slave-hw", t_to, 120.0):
            sampler.stop()
            out.update(cores=sampler.cores(), wall_s=sampler.wall_s, ticks=t_to - t_from)

    return control


def measure(max_ticks: int | None, **overrides) -> dict:
    """``run_cell`` in realtime; returns ``{"finals", "ok", "wall_s", "ticks", "cpu"}``
    (``cpu``: the steady-state sample of :func:`_cpu_sampler`, empty if the run ended
    before the window closed)."""
    from services.orchestrator import run_cell

    cfg = load_config(None, {"run.clock": "realtime", "run.max_ticks": max_ticks,
                             "transport.prefix": f"bench{uuid.uuid4().hex[:10]}",
                             **overrides})
    n = cfg.run.max_ticks or motion_ticks(cfg)
    cpu: dict = {}
    run = run_cell(cfg, control=_cpu_sampler(n, cpu))
    return {"finals": run.finals, "ok": run.ok, "wall_s": run.wall_s, "ticks": run.records.n,
            "exit_codes": run.exit_codes, "complete": run.complete, "cpu": cpu}


def _latency_figures(per_loop: dict[str, dict]) -> dict[str, float]:
    out: dict[str, float] = {}
    for side in ("slave", "master"):
        row = per_loop.get(side, {})
        for q in ("p50", "p99"):
            value = row.get(f"pose_to_torque_{q}_us")
            out[f"{side}_pose_to_torque_{q}_us"] = float("nan") if value is None else value
    return out


def motion_ticks(cfg) -> int:
    """Ticks of the configured operator motion."""
    from services.nodes import build

    return build.motion_of(cfg).ticks(1.0 / cfg.run.rate_hz)


def cpu_figures(cpu: dict, finals: dict | None = None, rate_hz: float = 1000.0
                ) -> dict[str, float | None]:
    """The cell's cores: each service's CPU over its own loop (all its threads, first tick
    to end, ``loop_cpu_s / loop_wall_s`` of its final statistics), summed, and µs of CPU
    per tick; with the ``/proc`` sample of the steady-state window (main thread and Zenoh's
    threads apart) where it was taken, and the loop thread's CPU per stage of a tick (median
    µs, ``<service>.stage.<stage>_p50_us``). NaN when a service did not report."""
    flat: dict[str, float | None] = {}
    stages: dict[str, float | None] = {}
    total = 0.0
    for name in SERVICES:
        loop = (finals or {}).get(name, {}).get("loop") or {}
        cores = loop_cores(loop)
        cores = float("nan") if cores is None else cores
        total += cores
        flat[f"{name}.cores"] = round(cores, 3)
        flat[f"{name}.cpu_us_per_tick"] = round(1e6 * cores / rate_hz, 1)
        for stage, us in ((loop.get("stage_cpu_us") or {}).get("p50") or {}).items():
            stages[f"{name}.stage.{stage}_p50_us"] = us  # LoopStats.stages
    flat = {"realtime_cell_cpu_cores": round(total, 3), **flat, **stages}
    # Pinned by site (run.cpu_affinity = "by_site"), each site's loops share one CPU, whose
    # FIFO time the kernel caps at sched_rt_runtime_us per sched_rt_period_us.
    for site in ("master", "slave"):
        flat[f"{site}_site_cores"] = round(flat[f"{site}.cores"] + flat[f"{site}-hw.cores"], 3)
    flat["rt_budget_per_cpu"] = rt_budget()
    sample = cpu.get("cores") or {}
    for name, threads in sample.items():
        flat[f"{name}.sampled_cores"] = threads.get("total", 0.0)
        flat[f"{name}.sampled_main_cores"] = threads.get("main", 0.0)
    if sample:
        flat["sample_wall_s"] = round(cpu.get("wall_s", 0.0), 3)
    return flat


def loop_figures(finals: dict, rate_hz: float = 1000.0) -> dict[str, dict]:
    """Per service: period p50/p99, p99 period error, misses %, compute p50/p99, CPU."""
    out = {}
    for name in SERVICES:
        loop = finals.get(name, {}).get("loop")
        if not loop:
            continue
        ticks = loop.get("ticks") or 0
        misses = loop.get("deadline_misses")
        out[name] = {
            "ticks": ticks,
            "period_p50_us": loop.get("period_p50_us"),
            "period_p99_us": loop.get("period_p99_us"),
            "period_error_p99_us": loop.get("period_error_p99_us"),
            "deadline_misses": misses,
            "deadline_misses_pct": None if misses is None or not ticks
            else 100.0 * misses / ticks,
            "compute_p50_us": loop.get("compute_p50_us"),
            "compute_p99_us": loop.get("compute_p99_us"),
            "cpu_s": loop.get("cpu_s"),
            "pose_to_torque_p50_us": loop.get("pose_to_torque_p50_us"),
            "pose_to_torque_p99_us": loop.get("pose_to_torque_p99_us"),
            "cpu_cores_over_run": None if not ticks or loop.get("cpu_s") is None
            else loop["cpu_s"] / (ticks / rate_hz),
        }
    return out


def _worst(per_loop: dict[str, dict], key: str) -> float:
    values = [row[key] for row in per_loop.values() if row.get(key) is not None]
    return max(values) if values else float("nan")


def bench(quick: bool, context: dict) -> dict[str, dict]:
    """``{"realtime_period_error": entry, "realtime_deadline_misses": entry}``."""
    res = measure(3000 if quick else 10000)
    per_loop = loop_figures(res["finals"])
    flat: dict[str, float | int | bool | None] = {
        "run_ok": res["ok"], "records_complete": res["complete"],
        "exit_codes_nonzero": sum(1 for c in res["exit_codes"].values() if c != 0),
        "ticks": res["ticks"], "wall_s": res["wall_s"],
        "loops_reporting": len(per_loop),
    }
    for name, row in per_loop.items():
        for key, value in row.items():
            flat[f"{name}.{key}"] = value
    flat["worst_period_error_p99_us"] = _worst(per_loop, "period_error_p99_us")
    flat["worst_deadline_misses_pct"] = _worst(per_loop, "deadline_misses_pct")
    flat["total_cpu_s"] = sum(row["cpu_s"] or 0.0 for row in per_loop.values())
    command = "teleop bench --only realtime"
    cpu = cpu_figures(res["cpu"], res["finals"])
    note = ("4 processes over Zenoh on loopback, demo motion, 1 kHz, the realtime set-up "
            "of run.*; worst loop; CPU seconds include each process's start-up")
    if len(per_loop) < len(SERVICES):
        note += f"; only {sorted(per_loop)} reported loop statistics"
    return {
        "realtime_period_error": entry(flat, "worst_period_error_p99_us",
                                       PERIOD_ERROR_TARGET_US, "µs", command, note=note),
        "realtime_deadline_misses": entry(
            {k: flat[k] for k in ("worst_deadline_misses_pct", "ticks", "run_ok")},
            "worst_deadline_misses_pct", MISS_TARGET_PCT, "%", command,
            note="per-loop figures under realtime_period_error"),
        "realtime_pose_to_torque": entry(
            _latency_figures(per_loop), "slave_pose_to_torque_p50_us",
            1e6 / 1000.0 + POSE_TO_TORQUE_MARGIN_US, "µs", command,
            note="master pose stamped -> the slave's torque put in the running cell (one "
                 "host's monotonic clock): sampling at the slave's next tick, transport, "
                 "compute; target one period + 150 µs"),
        "realtime_cell_cpu_cores": entry(
            cpu, "realtime_cell_cpu_cores", CELL_CPU_TARGET_CORES, "cores", command,
            note="the four services' CPU (all threads) per wall second over their loops; "
                 "sampled_*: /proc between "
                 f"{CPU_WINDOW[0]:.0%} and {CPU_WINDOW[1]:.0%} of the run"),
    }
