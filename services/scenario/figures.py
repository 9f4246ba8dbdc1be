"""The reliability figures every scenario run reports, whatever its assertions.

``figures(ctx)``: tracking RMS (the summary's ``position_rms_mm``), the largest operator and
contact forces, the fraction of ticks fully engaged, the largest peer-pose ages, the HOLD
and FADE latencies from the start of the first timeline event and the re-engagement
latency from its end (ticks), and each service's non-zero rejection counters.
"""

from __future__ import annotations

import numpy as np
from rich.table import Table

from services.scenario.signals import QUANTITIES

__all__ = ["FIGURE_UNITS", "figures", "figures_table"]

#: The unit of each figure, printed beside it (``teleop scenario run``).
FIGURE_UNITS = {
    "position_rms_mm": "mm",
    "max_operator_force_n": "N",
    "max_contact_force_n": "N",
    "engaged_fraction": "of the ticks",
    "max_age_s": "ticks",
    "max_age_m": "ticks",
    "first_event": "ticks",
    "hold_after_ticks": "ticks after the event's start",
    "fade_after_ticks": "ticks after the event's start",
    "reengaged_after_ticks": "ticks after the event's end",
    "rejected": "messages",
}


def _first(ctx, side: str, changes: tuple[str, ...], after: int | None) -> int | None:
    if after is None:
        return None
    hits = [t for t, c in ctx.transitions(side) if t >= after and c in changes]
    return None if not hits else hits[0] - after


def _max(ctx, name: str) -> float:
    return round(float(np.max(QUANTITIES[name](ctx.records.arrays))), 4)


def figures(ctx) -> dict:
    rms = ctx.summary["metrics"].get("position_rms_mm")
    out = {
        "position_rms_mm": None if rms is None else round(rms, 4),
        "max_operator_force_n": _max(ctx, "operator_force_n"),
        "max_contact_force_n": _max(ctx, "contact_force_n"),
        "engaged_fraction": round(float(QUANTITIES["engaged"](ctx.records.arrays).mean()), 4),
        "max_age_s": int(ctx.records["age_s"].max()),
        "max_age_m": int(ctx.records["age_m"].max()),
    }
    if ctx.scenario.timeline:
        ev = ctx.event(ctx.scenario.timeline[0].label)
        out["first_event"] = {"label": ev.label, "start": ev.start, "end": ev.end}
        out["hold_after_ticks"] = _first(ctx, "slave", ("ENGAGED->HOLD",), ev.start)
        out["fade_after_ticks"] = _first(ctx, "master", ("ENGAGED->FADE", "ALIGNING->FADE"),
                                         ev.start)
        out["reengaged_after_ticks"] = _first(ctx, "slave", ("HOLD->ENGAGED",), ev.end)
    out["rejected"] = {
        name: {k: v for k, v in final.get("rejected", {}).items() if v}
        for name, final in sorted(ctx.run.finals.items())
    }
    return out


def figures_table(figs: dict):
    """``figures(ctx)`` as a rich table: figure, value, unit (``—``: did not happen)."""
    table = Table(title="figures")
    for column, justify in (("figure", "left"), ("value", "right"), ("unit", "left")):
        table.add_column(column, justify=justify)
    for name, value in figs.items():
        if name == "first_event":
            value = f"{value['label']} {value['start']}–{value['end']}"
        elif name == "rejected":
            value = "; ".join(f"{svc}: {', '.join(f'{k} {n}' for k, n in counts.items())}"
                              for svc, counts in value.items() if counts) or "none"
        elif isinstance(value, float):
            value = f"{value:.4g}"
        table.add_row(name, "—" if value is None else str(value), FIGURE_UNITS.get(name, ""))
    return table
