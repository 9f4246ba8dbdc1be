"""Terminal output of a run: the summary table (rich)."""

from __future__ import annotations

from rich.console import Console
from rich.table import Table

from teleop_records.summary import THRESHOLDS, UNITS, format_value

__all__ = ["cpu_per_tick_us", "print_summary"]


_fmt = format_value


def cpu_per_tick_us(loop: dict) -> float | None:
    """A loop's CPU (all its threads, Zenoh's too) per tick it ran, µs: ``loop_cpu_s`` (first
    tick to end, start-up left out) over ``ticks``; None where the loop did not report it."""
    cpu_s, ticks = loop.get("loop_cpu_s"), loop.get("ticks")
    return None if cpu_s is None or not ticks else 1e6 * cpu_s / ticks


def print_summary(summary: dict, console: Console | None = None) -> None:
    console = console or Console()
    title = f"{summary['motion']} · clock {summary['clock']} · {summary['ticks']} ticks"
    table = Table(title=title)
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("bound", justify="right")
    table.add_column("unit")
    table.add_column("", justify="center")
    for name, value in summary["metrics"].items():
        bound = THRESHOLDS.get(name)
        ok = "" if bound is None or value is None else ("✓" if value <= bound else "✗")
        table.add_row(name, _fmt(value), _fmt(bound), UNITS.get(name, ""), ok)
    console.print(table)
    loops = Table(title="loops")
    for col in ("loop", "ticks", "period p50 µs", "period p99 µs", "compute p50 µs", "misses",
                "CPU µs/tick"):
        loops.add_column(col, justify="right")
    for name, st in summary["loops"].items():
        loops.add_row(
            name, _fmt(st["ticks"]), _fmt(st["period_p50_us"]), _fmt(st["period_p99_us"]),
            _fmt(st["compute_p50_us"]), _fmt(st["deadline_misses"]), _fmt(cpu_per_tick_us(st)),
        )
    console.print(loops)
    rejected = {
        service: {reason: n for reason, n in counts.items() if n}
        for service, counts in summary["rejected"].items()
    }
    rejected = {service: counts for service, counts in rejected.items() if counts}
    console.print(f"rejected messages: {rejected or 'none'}")
    states = ", ".join(f"{s['tick']}: {s['side']} {s['change'].replace('->', ' → ')}"
                       for s in summary["states"])
    console.print(f"safety transitions (tick: side FROM → TO): {states or 'none'}")
