"""Run ``teleop bench`` N times and print the median (and range) of every figure.

docs/performance.md quotes medians of 3 runs made with this script::

    /work/venv/bin/python benchmarks/bench_repeat.py [--runs 3] [--quick] [--only NAME]
        [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import statistics

from services.bench import run_all


def summarize(runs: list[dict]) -> dict[str, dict[str, dict]]:
    """``{entry: {figure: {"median", "min", "max"}}}`` over the runs (numbers only)."""
    out: dict[str, dict[str, dict]] = {}
    for name in runs[0]["benchmarks"]:
        figures: dict[str, dict] = {}
        for key, first in runs[0]["benchmarks"][name]["figures"].items():
            if isinstance(first, bool) or not isinstance(first, int | float):
                continue
            values = [r["benchmarks"][name]["figures"].get(key) for r in runs]
            values = [v for v in values if isinstance(v, int | float)]
            if values:
                figures[key] = {"median": statistics.median(values), "min": min(values),
                                "max": max(values)}
        e = runs[0]["benchmarks"][name]
        figures["_met"] = {"runs_met": sum(bool(r["benchmarks"][name]["met"]) for r in runs),
                           "target": e.get("target"), "figure": e.get("figure")}
        out[name] = figures
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--only", action="append")
    parser.add_argument("--json", help="write the runs and the summary here")
    args = parser.parse_args()
    runs = [run_all(quick=args.quick, only=args.only) for _ in range(args.runs)]
    summary = summarize(runs)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"summary": summary, "runs": runs}, f, indent=2, default=str)
    for name, figures in summary.items():
        met = figures.pop("_met")
        print(f"{name}: {met['figure']} target {met['target']}, met in {met['runs_met']}/"
              f"{args.runs} runs")
        for key, s in figures.items():
            print(f"  {key:42s} median {s['median']:10.4g}  [{s['min']:.4g} .. {s['max']:.4g}]")


if __name__ == "__main__":
    main()
