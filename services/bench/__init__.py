"""``teleop bench``: performance figures of the stack against their targets.

The one door to every benchmark of the project. :func:`run_all` runs them (``quick`` for a
~4 minute pass, ``only`` to select groups or entries) and returns ``{"machine": {...},
"run": {...}, "benchmarks": {name: {"figures", "figure", "target", "unit", "kind", "ratio",
"met", "command"}}}``; :func:`print_table` prints it. Groups (one module each, registered
in :data:`services.bench.runner.GROUPS`): ``tick`` (controller compute), ``reference``
(the one-process loop), ``codec``, ``sim`` (the simulated arms' ticks), ``zenoh`` (raw
round trip), ``e2e`` (master pose → slave torque through the stack), ``security`` (TLS and
ACL), ``recorder`` (the .rrd sink), ``floor`` (the transport alone), ``realtime`` (loop
jitter of the four processes), ``recorder_loops`` (the loops with and without the
recorder), ``cells`` (N cells through one router). See docs/performance.md.

Imports are deferred so that the benchmark's helper processes (``python -m
services.bench.zenoh_raw --echo``, ``python -m services.bench.e2e_peer``) load only what
they use.
"""

from __future__ import annotations

__all__ = ["print_table", "run_all"]


def run_all(quick: bool = False, only: list[str] | None = None, progress=None) -> dict:
    """See :func:`services.bench.runner.run_all`."""
    from services.bench.runner import run_all as _run_all

    return _run_all(quick=quick, only=only, progress=progress)


def print_table(results: dict, file=None) -> None:
    """See :func:`services.bench.table.print_table`."""
    from services.bench.table import print_table as _print_table

    _print_table(results, file=file)
