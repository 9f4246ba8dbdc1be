"""``print_table(results)``: the results of :func:`services.bench.run_all` as plain text."""

from __future__ import annotations

import math
import sys
from typing import TextIO

__all__ = ["format_table", "print_table"]


def _num(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value) or math.isinf(value):
            return str(value)
        if abs(value) >= 100:
            return f"{value:.0f}"
        return f"{value:.3g}" if abs(value) < 1 else f"{value:.1f}"
    return str(value)


def _summary_rows(benchmarks: dict) -> list[tuple[str, ...]]:
    rows = [("benchmark", "figure", "value", "target", "ratio", "met")]
    for name, e in benchmarks.items():
        if e.get("error"):
            rows.append((name, "ERROR", e["error"][:60], "-", "-", "no"))
            continue
        sign = "≤" if e["kind"] == "max" else "≥"
        unit = e["unit"] or ""
        rows.append((name, e["figure"], f"{_num(e['figures'][e['figure']])} {unit}",
                     f"{sign} {_num(e['target'])} {unit}", f"{e['ratio']:.2f}",
                     "yes" if e["met"] else "NO"))
    return rows


def format_table(results: dict) -> str:
    """The summary table, then every entry's figures and its command."""
    m = results.get("machine", {})
    lines = [f"machine: {m.get('cpu_count')} CPUs ({m.get('cpu_model')}), load "
             f"{m.get('load_average_1_5_15')}, Python {m.get('python')}, numpy "
             f"{m.get('numpy')}, zenoh {m.get('eclipse-zenoh')} — {m.get('note', '')}", ""]
    rows = _summary_rows(results.get("benchmarks", {}))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for k, row in enumerate(rows):
        cells = (cell.ljust(w) for cell, w in zip(row, widths, strict=True))
        lines.append("  ".join(cells).rstrip())
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    for name, e in results.get("benchmarks", {}).items():
        lines += ["", f"{name}  ({e['command']})"]
        if e.get("note"):
            lines.append(f"  {e['note']}")
        for key, value in e.get("figures", {}).items():
            lines.append(f"  {key:<40} {_num(value)}")
    return "\n".join(lines)


def print_table(results: dict, file: TextIO | None = None) -> None:
    """Print :func:`format_table` of ``results`` (to stdout by default)."""
    print(format_table(results), file=file or sys.stdout)
