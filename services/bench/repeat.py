"""``teleop bench --repeat N``: the median and range of every figure over N runs.

docs/performance.md quotes medians of 3 runs made this way (formerly
``benchmarks/bench_repeat.py``).
"""

from __future__ import annotations

import statistics
from typing import TextIO

__all__ = ["format_summary", "print_summary", "summarize"]


def summarize(runs: list[dict]) -> dict[str, dict[str, dict]]:
    """``{entry: {figure: {"median", "min", "max"}, "_met": {...}}}`` over the runs of
    :func:`services.bench.run_all` (numeric figures only; booleans are not numbers here)."""
    out: dict[str, dict[str, dict]] = {}
    for name in runs[0]["benchmarks"]:
        figures: dict[str, dict] = {}
        for key, first in runs[0]["benchmarks"][name]["figures"].items():
            if isinstance(first, bool) or not isinstance(first, int | float):
                continue
            values = [r["benchmarks"].get(name, {}).get("figures", {}).get(key) for r in runs]
            values = [v for v in values if isinstance(v, int | float)]
            if values:
                figures[key] = {"median": statistics.median(values), "min": min(values),
                                "max": max(values)}
        e = runs[0]["benchmarks"][name]
        figures["_met"] = {"runs_met": sum(bool(r["benchmarks"].get(name, {}).get("met"))
                                           for r in runs),
                           "target": e.get("target"), "figure": e.get("figure")}
        out[name] = figures
    return out


def format_summary(summary: dict[str, dict[str, dict]], runs: int) -> str:
    """One line per entry (target met in how many runs), then each figure's median [range]."""
    lines = []
    for name, figures in summary.items():
        met = figures["_met"]
        lines.append(f"{name}: {met['figure']} target {met['target']}, met in "
                     f"{met['runs_met']}/{runs} runs")
        for key, s in figures.items():
            if key != "_met":
                lines.append(f"  {key:42s} median {s['median']:10.4g}  "
                             f"[{s['min']:.4g} .. {s['max']:.4g}]")
    return "\n".join(lines)


def print_summary(summary: dict[str, dict[str, dict]], runs: int,
                  file: TextIO | None = None) -> None:
    print(format_summary(summary, runs), file=file)
