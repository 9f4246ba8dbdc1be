"""The ``teleop bench`` command as a plain function (the typer command is mounted in
:mod:`services.cli`)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from services.bench.repeat import print_summary, summarize
from services.bench.runner import run_all
from services.bench.table import print_table

__all__ = ["bench_command"]


def bench_command(quick: bool = False, json_path: str | Path | None = None,
                  only: list[str] | None = None, repeat: int = 1) -> int:
    """Run the benchmarks, print the table, write the JSON; the exit code.

    ``repeat`` > 1 runs them that many times and prints, after each run's table, the median
    and range of every figure (:mod:`services.bench.repeat`); the JSON is then
    ``{"summary", "runs"}``. 0 when every benchmark ran (met or not: a missed target is a
    figure, not a failure), 1 when one raised, 2 for an unknown ``only`` name or a
    ``repeat`` below 1.
    """
    if repeat < 1:
        print(f"error: repeat: expected at least 1, got {repeat}", file=sys.stderr)
        return 2
    runs = []
    for _ in range(repeat):
        try:
            results = run_all(quick=quick, only=only,
                              progress=lambda g: print(f"running {g} ...", file=sys.stderr,
                                                       flush=True))
        except ValueError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        print_table(results)
        runs.append(results)
    data: dict = runs[0]
    if repeat > 1:
        summary = summarize(runs)
        print(f"\nover {repeat} runs:")
        print_summary(summary, repeat)
        data = {"summary": summary, "runs": runs}
    if json_path is not None:
        Path(json_path).write_text(json.dumps(data, indent=2, default=str) + "\n")
    failed = any(e.get("error") for r in runs for e in r["benchmarks"].values())
    return 1 if failed else 0
