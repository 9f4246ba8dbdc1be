"""Loop period with and without the recorder service: ``python -m
services.recorder.bench_loops [--repeats 3] [--ticks 3000] [--scenario free_space]``.

Runs the cell (``services.orchestrator.run_cell``, real processes over Zenoh) with
``run.clock = "realtime"``, alternately without any sink and with the recorder writing an
.rrd (``recorder.sinks.rrd_path``), ``--repeats`` times each, and prints per service the
median over the runs of ``finals[service]["loop"]``: ``period_p50_us``, ``period_p99_us``,
``deadline_misses`` (periods over 1.5 × the control period), and the recorder's own
``recorded_ticks`` / ``gaps``. Every run gets its own key prefix, so runs never see each
other's traffic.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import uuid
from pathlib import Path

import numpy as np

__all__ = ["LOOP_KEYS", "main", "medians", "run_once"]

LOOP_KEYS = ("ticks", "period_p50_us", "period_p99_us", "deadline_misses", "compute_p50_us")


def run_once(ticks: int, scenario: str, rrd: Path | None) -> dict:
    """One realtime run; ``{service: final dict}`` plus ``"_wall_s"``, ``"_ok"``,
    ``"_complete"`` and ``"_exit_codes"``."""
    from services.config import load_config
    from services.orchestrator import run_cell

    overrides = {
        "transport.prefix": f"bench-{uuid.uuid4().hex[:10]}",
        "run.scenario": scenario, "run.clock": "realtime", "run.max_ticks": ticks,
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


def _table(title: str, figures: dict[str, dict[str, float | None]]) -> str:
    lines = [title, f"  {'service':10s} " + " ".join(f"{k:>15s}" for k in LOOP_KEYS)]
    for service, f in figures.items():
        cells = " ".join(f"{'-' if f.get(k) is None else format(f[k], '.0f'):>15s}"
                         for k in LOOP_KEYS)
        extra = "".join(f"  {k}={f[k]:.0f}" for k in ("recorded_ticks", "gaps") if k in f)
        lines.append(f"  {service:10s} {cells}{extra}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--ticks", type=int, default=3000)
    parser.add_argument("--scenario", default="free_space")
    parser.add_argument("--json", type=Path, help="also write every run's finals here")
    args = parser.parse_args(argv)
    runs: dict[str, list[dict]] = {"without recorder": [], "with recorder (.rrd)": []}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeats):  # alternate, so that slow drifts of load hit both
            runs["without recorder"].append(run_once(args.ticks, args.scenario, None))
            rrd = Path(tmp) / f"run{i}.rrd"
            runs["with recorder (.rrd)"].append(run_once(args.ticks, args.scenario, rrd))
            print(f"repeat {i + 1}/{args.repeats} done", flush=True)
    for title, rs in runs.items():
        ok = sum(r["_ok"] for r in rs)
        wall = np.median([r["_wall_s"] for r in rs])
        print(_table(f"{title}: median of {len(rs)} runs ({ok} ok), {args.ticks} ticks "
                     f"{args.scenario}, clock realtime, median wall {wall:.1f} s",
                     medians(rs)))
    if args.json:
        args.json.write_text(json.dumps(runs, indent=1, default=str))


if __name__ == "__main__":  # pragma: no cover
    main()
