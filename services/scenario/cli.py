"""``teleop scenario run FILE|NAME [--json PATH]``, ``teleop scenario run-all [--clock]
[--only A,B] [--json PATH]`` (the library, one line each) and ``teleop scenario list``.

Mounted by ``services.cli``: ``app.add_typer(scenario_app, name="scenario")``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

__all__ = ["scenario_app"]

scenario_app = typer.Typer(help="Scripted fault and latency injection scenarios.",
                           no_args_is_help=True)

_MARK = {"PASS": "PASS ", "FAIL": "FAIL ", "XFAIL": "XFAIL", "XPASS": "XPASS", "SKIP": "SKIP "}


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items()) + "}"
    return str(value)


def _line(a, clock: str) -> str:
    """One assertion's verdict, name, measured value and bound."""
    if a.skipped is not None:
        return f"{_MARK[a.verdict]} {a.name}: not on clock {clock} ({a.skipped})"
    line = f"{_MARK[a.verdict]} {a.name}: {_fmt(a.value)} (bound {_fmt(a.bound)})"
    if a.known_failure:
        line += f"  [known failure: {a.known_failure}]"
    return line


@scenario_app.command("run")
def run_cmd(
    scenario: Annotated[str, typer.Argument(help="A scenario file or a library name.")],
    json_path: Annotated[Path | None, typer.Option("--json", help="Write the result here.")]
    = None,
    logs: Annotated[bool, typer.Option("--logs", help="Stream the services' logs.")] = False,
    out: Annotated[Path | None, typer.Option(
        "--out", help="Folder for the recording and report (default runs/scenario-NAME-TIME).",
    )] = None,
    no_record: Annotated[bool, typer.Option("--no-record", help="No recording, no report.")]
    = False,
    clock: Annotated[str | None, typer.Option(
        "--clock", help="Run on this clock instead of the scenario's own: sim or realtime.",
    )] = None,
) -> None:
    """Run a scenario with real processes and check its assertions (exit 1 on a failure)."""
    import time

    from services.scenario.model import ScenarioError, load_scenario
    from services.scenario.runner import run_scenario, write_result

    try:
        sc = load_scenario(scenario)
        if clock is not None:
            sc = sc.with_clock(clock)
    except ScenarioError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    typer.echo(f"scenario {sc.name}: {sc.description}")
    if out is None and not no_record:
        out = Path("runs") / f"scenario-{sc.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    rrd = None if no_record else out / "recording.rrd"
    result = run_scenario(sc, echo=typer.echo if logs else None, record_to=rrd)
    for a in result.assertions:
        typer.echo(_line(a, sc.clock))
    typer.echo("figures: " + _fmt(result.figures))
    run = result.run
    typer.echo(f"{run.records.n} ticks in {run.wall_s:.1f} s wall; exit codes {run.exit_codes}")
    if json_path is not None:
        write_result(result, json_path)
    if rrd is not None and rrd.exists():
        from dashboards.report import report

        page = report(rrd, out, config=result.config)
        typer.echo(f"recording: {rrd}; report: {page.html}")
    if not result.passed:
        typer.echo(f"FAILED: {sc.name}", err=True)
        raise typer.Exit(1)
    typer.echo(f"PASSED: {sc.name}")


@scenario_app.command("run-all")
def run_all_cmd(
    clock: Annotated[str | None, typer.Option(
        "--clock", help="Run every scenario on this clock: sim or realtime.")] = None,
    only: Annotated[str | None, typer.Option(
        "--only", help="Comma-separated library names (default: all of them).")] = None,
    json_path: Annotated[Path | None, typer.Option(
        "--json", help="Write every result here (a list).")] = None,
) -> None:
    """Run the library (no recordings): one line per scenario with its failed assertions;
    exit 1 if any scenario failed. ``--clock realtime`` is how the realtime figures of
    docs/faults.md are measured."""
    from services.scenario.model import ScenarioError, library_names, load_scenario
    from services.scenario.runner import run_scenario

    names = library_names() if only is None else [n.strip() for n in only.split(",") if n]
    try:
        scenarios = [load_scenario(n) for n in names]
        if clock is not None:
            scenarios = [sc.with_clock(clock) for sc in scenarios]
    except ScenarioError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    results, failed = [], []
    for sc in scenarios:
        result = run_scenario(sc)
        results.append(result.as_json())
        bad = [a for a in result.assertions if not a.ok]
        counted = [a for a in result.assertions if a.skipped is None]
        mark = "PASS" if result.passed else "FAIL"
        typer.echo(f"{mark} {sc.name:<29} {len(counted) - len(bad)}/{len(counted)} "
                   f"({result.run.wall_s:.0f} s)"
                   + "".join(f"\n       {_line(a, sc.clock)}" for a in bad))
        if not result.passed:
            failed.append(sc.name)
    typer.echo(f"{len(scenarios) - len(failed)}/{len(scenarios)} scenarios passed"
               + (f"; failed: {', '.join(failed)}" if failed else ""))
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(results, indent=1, default=str) + "\n")
    if failed:
        raise typer.Exit(1)


@scenario_app.command("list")
def list_cmd(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """List the library scenarios."""
    from services.scenario.model import library_names, load_scenario

    rows = []
    for name in library_names():
        sc = load_scenario(name)
        rows.append({"name": sc.name, "operator": sc.operator, "clock": sc.clock,
                     "ticks": sc.max_ticks,
                     "timeline": sorted({e.kind for e in sc.timeline}),
                     "assertions": len(sc.assertions), "description": sc.description})
    if as_json:
        typer.echo(json.dumps(rows, indent=2))
        return
    for r in rows:
        typer.echo(f"{r['name']:<29} {r['operator']:<13} {','.join(r['timeline']) or '-':<18} "
                   f"{r['description']}")


@scenario_app.command("show")
def show_cmd(scenario: Annotated[str, typer.Argument(help="A scenario file or library name.")]
             ) -> None:
    """Print a scenario file."""
    from services.scenario.model import ScenarioError, resolve

    try:
        typer.echo(resolve(scenario).read_text())
    except ScenarioError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
