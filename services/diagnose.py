"""Why a networked run failed, in words: which loop fell behind, by how much, what to do.

``teleop demo`` prints these lines under its FAILED line. They come from what the run
already has: each service's final loop statistics (``LoopStats.summary``), the telemetry
rows that arrived per service, the motion's tick count and the safety transitions.
"""

from __future__ import annotations

from services.procs.timing import loop_cores
from teleop_config.names import SERVICES, SIDE_OF

__all__ = ["explain"]

#: Services whose periods matter (their loops run at the cell's rate).
_LOOPS = SERVICES
#: Where to look, by what went wrong.
_LOOK = {
    "missing": "a service ended early or its telemetry was lost: its log is printed above "
               "(--logs streams it live)",
    "late": "the machine could not give the loops their periods: other load, or the "
            "realtime settings (docs/performance.md, 'Realtime settings': run.realtime_priority, "
            "run.cpu_affinity; 'RT throttling': a site's loops near the kernel's realtime "
            "budget); `teleop status` shows each loop live, `teleop bench --only "
            "realtime_cell_cpu_cores` what the cell needs",
    "cascade": "the safety machines tripped over and over: late peer poses (the misses "
               "above) or a link fault; docs/architecture.md, 'Safety state machine'",
}


def explain(finals: dict[str, dict], rows: dict[str, int], n_ticks: int, clock: str,
            transitions: int = 0, rt_budget_share: float | None = None) -> list[str]:
    """Lines naming the loops that fell behind, worst first, what each site's loops used of
    their CPU (against ``rt_budget_share``, the kernel's realtime budget, where known), and
    where to look."""
    lines, causes = [], []
    for name in _LOOPS:
        got = rows.get(name, 0)
        if name not in finals:
            lines.append(f"{name}: no final report ({got} of {n_ticks} ticks arrived)")
            causes.append("missing")
            continue
        loop = finals[name].get("loop") or {}
        ticks = loop.get("ticks") or 0
        if ticks < n_ticks and clock == "sim":
            lines.append(f"{name}: ran {ticks} of {n_ticks} ticks")
            causes.append("missing")
        if got < ticks:
            lines.append(f"{name}: {ticks - got} of its {ticks} ticks' telemetry never "
                         f"arrived")
            causes.append("missing")
    behind = []
    for name in _LOOPS:
        loop = (finals.get(name) or {}).get("loop") or {}
        misses, ticks = loop.get("deadline_misses"), loop.get("ticks") or 0
        if clock != "realtime" or misses is None or not ticks:
            continue
        skipped = loop.get("skipped_ticks") or 0
        share = 100.0 * misses / ticks
        if share >= 0.5 or skipped:
            behind.append((share, name, misses, ticks, loop.get("period_p99_us"), skipped))
    for share, name, misses, ticks, p99, skipped in sorted(behind, reverse=True):
        text = f"{name} fell behind: {misses} of {ticks} periods late ({share:.1f} %)"
        if p99 is not None:
            text += f", p99 period {p99 / 1e3:.2f} ms"
        if skipped:
            text += f", {skipped} ticks skipped"
        lines.append(text)
        causes.append("late")
    if behind:
        lines.extend(_site_load(finals, rt_budget_share))
    if transitions > 8:
        lines.append(f"{transitions} safety transitions")
        causes.append("cascade")
    for cause in dict.fromkeys(causes):
        lines.append(f"where to look: {_LOOK[cause]}")
    return lines


def _site_load(finals: dict[str, dict], budget: float | None) -> list[str]:
    """Each site's two loops' CPU (all their threads, first tick to end) in cores: with
    ``run.cpu_affinity = "by_site"`` the share of the one CPU they run on."""
    lines = []
    for site in ("master", "slave"):
        used = [loop_cores((finals.get(name) or {}).get("loop") or {})
                for name in _LOOPS if SIDE_OF[name] == site]
        if None not in used:
            text = f"{site} site: its loops used {sum(used):.2f} of a CPU"
            if budget is not None and budget < 1.0:
                text += (f" (the kernel stops FIFO loops beyond {budget:.2f} of a CPU a "
                         f"period: RT throttling)")
            lines.append(text)
    return lines
