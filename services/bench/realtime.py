"""Realtime loop jitter: the four services as processes over Zenoh, ``--clock realtime``.

:func:`services.orchestrator.run_cell` runs the demo scenario (quick: its first 3000 ticks)
with every loop on the wall clock at 1 kHz; each service reports its loop statistics in
its final telemetry (``finals[service]["loop"]``, :class:`services.procs.timing.LoopStats`):
period (start to start) p50/p99, p99 |period − 1 ms|, deadline misses (a period longer than
1.5 ms), compute time, and the process's CPU seconds (whole life, start-up included).

Targets, per loop and taken over the worst loop: p99 period error ≤ 500 µs, deadline misses
< 0.5 % of the ticks. Nothing here tunes the services; this measures them as configured.
"""

from __future__ import annotations

import uuid

from services.bench.result import entry
from services.config import load_config
from services.procs import SERVICES

__all__ = ["MISS_TARGET_PCT", "PERIOD_ERROR_TARGET_US", "bench", "loop_figures", "measure"]

PERIOD_ERROR_TARGET_US = 500.0
MISS_TARGET_PCT = 0.5


def measure(max_ticks: int | None, **overrides) -> dict:
    """``run_cell`` in realtime; returns ``{"finals", "ok", "wall_s", "ticks"}``."""
    from services.orchestrator import run_cell

    cfg = load_config(None, {"run.clock": "realtime", "run.max_ticks": max_ticks,
                             "transport.prefix": f"bench{uuid.uuid4().hex[:10]}",
                             **overrides})
    run = run_cell(cfg)
    return {"finals": run.finals, "ok": run.ok, "wall_s": run.wall_s, "ticks": run.records.n,
            "exit_codes": run.exit_codes, "complete": run.complete}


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
    note = ("4 processes over Zenoh on loopback, demo scenario, 1 kHz, normal scheduling; "
            "worst loop; CPU seconds include each process's start-up")
    if len(per_loop) < len(SERVICES):
        note += f"; only {sorted(per_loop)} reported loop statistics"
    return {
        "realtime_period_error": entry(flat, "worst_period_error_p99_us",
                                       PERIOD_ERROR_TARGET_US, "µs", command, note=note),
        "realtime_deadline_misses": entry(
            {k: flat[k] for k in ("worst_deadline_misses_pct", "ticks", "run_ok")},
            "worst_deadline_misses_pct", MISS_TARGET_PCT, "%", command,
            note="per-loop figures under realtime_period_error"),
    }
