"""The ``teleop bench`` command as a plain function (the typer command is mounted in
:mod:`services.cli`)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from services.bench.runner import run_all
from services.bench.table import print_table

__all__ = ["bench_command"]


def bench_command(quick: bool = False, json_path: str | Path | None = None,
                  only: list[str] | None = None) -> int:
    """Run the benchmarks, print the table, write the JSON; the exit code.

    0 when every benchmark ran (met or not: a missed target is a figure, not a failure),
    1 when one raised, 2 for an unknown ``only`` name.
    """
    try:
        results = run_all(quick=quick, only=only,
                          progress=lambda g: print(f"running {g} ...", file=sys.stderr,
                                                   flush=True))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print_table(results)
    if json_path is not None:
        Path(json_path).write_text(json.dumps(results, indent=2, default=str) + "\n")
    return 1 if any(e.get("error") for e in results["benchmarks"].values()) else 0
