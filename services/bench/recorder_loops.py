"""Loop period with and without the recorder service, ``teleop bench --only recorder_loops``.

Runs the cell (``services.orchestrator.run_cell``, real processes over Zenoh) with
``run.clock = "realtime"`` and the ``free_space`` motion, alternately without any sink
and with the recorder writing an .rrd (``recorder.sinks.rrd_path``: the recorder as a fifth
process), ``repeats`` times each (alternated, so that slow drifts of the machine's load hit
both), and takes per service the median over the runs of ``finals[service]["loop"]``:
``period_p50_us``, ``period_p99_us``, ``deadline_misses`` (periods over 1.5 × the control
period), ``compute_p50_us``, and the recorder's own ``recorded_ticks`` / ``gaps``. Every run
gets its own key prefix, so runs never see each other's traffic.

Figure: the worst service's period p99 with the recorder over its p99 without; target
≤ 1.1 (the recorder costs the loops at most 10 % of their p99). Quick: 1 pair of 2000-tick
runs; full: 3 pairs of 3000.
"""

from __future__ import annotations

import tempfile
import uuid
from pathlib import Path

import numpy as np

from services.bench.result import entry

__all__ = ["LOOP_KEYS", "P99_RATIO_TARGET", "bench", "measure", "medians", "run_once"]

LOOP_KEYS = ("ticks", "period_p50_us", "period_p99_us", "deadline_misses", "compute_p50_us")
P99_RATIO_TARGET = 1.1
_SERVICES = ("master-hw", "master", "slave", "slave-hw")


def run_once(ticks: int, motion: str, rrd: Path | None) -> dict:
    """One realtime run; ``{service: final dict}`` plus ``"_wall_s"``, ``"_ok"``,
    ``"_complete"`` and ``"_exit_codes"``."""
    from services.orchestrator import run_cell
    from teleop_config.cell import load_config

    overrides = {
        "transport.prefix": f"bench-{uuid.uuid4().hex[:10]}",
        "run.motion": motion, "run.clock": "realtime", "run.max_ticks": ticks,
    }
    if rrd is not None:
        overrides["recorder.sinks.rrd_path"] = str(rrd)
    run = run_cell(load_config(overrides=overrides))
    out = {name: dict(final) for name, final in run.finals.items()}
    out["_wall_s"] = run.wall_s
    out["_ok"] = run.ok
    out["_complete"] = run.complete
    out["_exit_codes"] = dict(run.exit_codes)
    return out


def medians(runs: list[dict]) -> dict[str, dict[str, float | None]]:
    """Per service, the median over ``runs`` of each loop figure (None where absent)."""
    services = sorted({s for r in runs for s in r if not s.startswith("_")})
    out: dict[str, dict[str, float | None]] = {}
    for service in services:
        finals = [r.get(service, {}) for r in runs]
        figures = {}
        for key in LOOP_KEYS:
            values = [f.get("loop", {}).get(key) for f in finals]
            values = [v for v in values if v is not None]
            figures[key] = float(np.median(values)) if values else None
        for key in ("recorded_ticks", "gaps"):
            values = [f[key] for f in finals if key in f]
            if values:
                figures[key] = float(np.median(values))
        out[service] = figures
    return out


def measure(repeats: int = 3, ticks: int = 3000,
            motion: str = "free_space") -> dict[str, list[dict]]:
    """``{"without": [run, ...], "with": [run, ...]}`` of :func:`run_once`, alternated."""
    runs: dict[str, list[dict]] = {"without": [], "with": []}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            runs["without"].append(run_once(ticks, motion, None))
            runs["with"].append(run_once(ticks, motion, Path(tmp) / f"run{i}.rrd"))
    return runs


def bench(quick: bool, context: dict) -> dict[str, dict]:
    """``{"recorder_loop_p99_ratio": entry}`` for :func:`services.bench.run_all`."""
    repeats, ticks = (1, 2000) if quick else (3, 3000)
    runs = measure(repeats, ticks)
    figures: dict[str, float | int | None] = {"runs_each": repeats, "ticks": ticks}
    ratios = []
    for label, rs in runs.items():
        figures[f"{label}_ok_runs"] = sum(bool(r["_ok"]) for r in rs)
        for service, f in medians(rs).items():
            for key, value in f.items():
                if key != "ticks":
                    figures[f"{label}.{service}.{key}"] = value
    for service in _SERVICES:
        without = figures.get(f"without.{service}.period_p99_us")
        with_ = figures.get(f"with.{service}.period_p99_us")
        if without and with_:
            ratios.append(with_ / without)
    figures["worst_p99_ratio"] = max(ratios) if len(ratios) == len(_SERVICES) else float("nan")
    return {"recorder_loop_p99_ratio": entry(
        figures, "worst_p99_ratio", P99_RATIO_TARGET, "×", "teleop bench --only recorder_loops",
        note="realtime free_space runs without / with the recorder writing an .rrd, alternated; "
             "per service the median over the runs; ratio = worst service's period p99 "
             "with / without",
    )}
