"""``teleop scenario run FILE|NAME [--json PATH]``, ``teleop scenario run-all [--clock]
[--only A,B] [--json PATH]`` (the library, one line each) and ``teleop scenario list``.

Mounted by ``services.cli``: ``app.add_typer(scenario_app, name="scenario")``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from services.cli_choices import Clock, plain
from teleop_config.bounds import MAX_RUN_TICKS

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


#: Bounds of the scenario file's own numbers (services/scenario/model.py does not check
#: them yet; a duration of ``inf`` crashed in ``cell_config``): a run's length within the
#: longest run (teleop_config.bounds.MAX_RUN_TICKS), its wall-clock timeout within ten
#: times the default 600 s (beyond it a hung run goes unnoticed for hours).
_SCENARIO_BOUNDS = {
    "max_ticks": (1, MAX_RUN_TICKS, "ticks of the longest run (an hour at 1 kHz)"),
    "duration_s": (0.0, MAX_RUN_TICKS / 1000.0, "s: the longest run at 1 kHz"),
    "timeout_s": (0.0, 6000.0, "s of wall time for one run"),
}


def _load(name_or_path: str):
    """``load_scenario`` with the scenario's own numbers checked first (finite, bounded):
    :class:`ScenarioError` naming the field."""
    import math
    import tomllib

    from services.scenario.model import ScenarioError, load_scenario, resolve

    path = resolve(name_or_path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ScenarioError(f"{path.name}: {exc}") from None
    for field, (lo, hi, why) in _SCENARIO_BOUNDS.items():
        value = data.get(field)
        if isinstance(value, bool) or not isinstance(value, int | float):
            continue  # absent, or the model names the wrong type
        if not math.isfinite(value) or not lo <= value <= hi:
            raise ScenarioError(f"{path.name}: invalid scenario:\n  {field}: {value!r} is out "
                                f"of bounds: {lo:g} <= x <= {hi:g}; {why}")
    try:
        return load_scenario(path)
    except (OverflowError, ValueError) as exc:
        if isinstance(exc, ScenarioError):
            raise
        raise ScenarioError(f"{path.name}: invalid scenario: {exc}") from None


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
    clock: Annotated[Clock | None, typer.Option(
        "--clock", help="Run on this clock instead of the scenario's own.",
    )] = None,
    in_process: Annotated[bool, typer.Option(
        "--in-process", help="Lockstep in this process, through the same fault channels "
        "(network impairments only; no recording).")] = False,
) -> None:
    """Run a scenario with real processes and check its assertions (exit 1 on a failure)."""
    import time

    from services.scenario.in_process import in_process_refusal
    from services.scenario.model import ScenarioError
    from services.scenario.runner import run_scenario, write_result

    try:
        sc = _load(scenario)
        if clock is not None:
            sc = sc.with_clock(plain(clock))
        why = in_process_refusal(sc.cell_config()) if in_process else None
        if why is not None:
            raise ScenarioError(f"{sc.name}: {why}")
    except ScenarioError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    typer.echo(f"scenario {sc.name}: {sc.description}")
    no_record = no_record or in_process
    if out is None and not no_record:
        out = Path("runs") / f"scenario-{sc.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    rrd = None if no_record else out / "recording.rrd"
    result = run_scenario(sc, echo=typer.echo if logs else None, record_to=rrd,
                          in_process=in_process)
    for a in result.assertions:
        typer.echo(_line(a, sc.clock))
    from rich.console import Console

    from services.scenario.figures import figures_table

    Console().print(figures_table(result.figures))
    run = result.run
    typer.echo(f"{run.records.n} ticks in {run.wall_s:.1f} s wall; exit codes {run.exit_codes}")
    if json_path is not None:
        write_result(result, json_path)
    if rrd is not None and rrd.exists():
        from dashboards.report import report
        from dashboards.verdict import SCENARIO_JSON

        write_result(result, out / SCENARIO_JSON)  # the report's verdict, now and later
        page = report(rrd, out, config=result.config)
        typer.echo(f"recording: {rrd}; report: {page.html} (verdict: the assertions above)")
    if not result.passed:
        typer.echo(f"FAILED: {sc.name}", err=True)
        raise typer.Exit(1)
    typer.echo(f"PASSED: {sc.name}")


@scenario_app.command("run-all")
def run_all_cmd(
    clock: Annotated[Clock | None, typer.Option(
        "--clock", help="Run every scenario on this clock (default: each scenario's own).")]
    = None,
    only: Annotated[str | None, typer.Option(
        "--only", help="Comma-separated library names (default: all of them).")] = None,
    json_path: Annotated[Path | None, typer.Option(
        "--json", help="Write every result here (a list).")] = None,
    in_process: Annotated[bool, typer.Option(
        "--in-process", help="Run in this process what can be (lockstep, network "
        "impairments only), the rest with processes.")] = False,
) -> None:
    """Run the library (no recordings): one line per scenario with its failed assertions;
    exit 1 if any scenario failed. With --clock realtime it measures the realtime figures of
    docs/faults.md."""
    from services.scenario.in_process import in_process_refusal
    from services.scenario.model import ScenarioError, library_names
    from services.scenario.runner import run_scenario

    names = library_names() if only is None else [n.strip() for n in only.split(",") if n]
    try:
        scenarios = [_load(n) for n in names]
        if clock is not None:
            scenarios = [sc.with_clock(plain(clock)) for sc in scenarios]
    except ScenarioError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    results, failed = [], []
    for sc in scenarios:
        here = in_process and in_process_refusal(sc.cell_config()) is None
        result = run_scenario(sc, in_process=here)
        results.append(result.as_json())
        bad = [a for a in result.assertions if not a.ok]
        counted = [a for a in result.assertions if a.skipped is None]
        mark = "PASS" if result.passed else "FAIL"
        where = "in process" if here else "processes"
        typer.echo(f"{mark} {sc.name:<29} {len(counted) - len(bad)}/{len(counted)} "
                   f"({result.run.wall_s:.0f} s, {where})"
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
        rows.append({"name": sc.name, "motion": sc.motion, "clock": sc.clock,
                     "ticks": sc.max_ticks,
                     "timeline": sorted({e.kind for e in sc.timeline}),
                     "assertions": len(sc.assertions), "description": sc.description})
    if as_json:
        typer.echo(json.dumps(rows, indent=2))
        return
    for r in rows:
        typer.echo(f"{r['name']:<29} {r['motion']:<13} {','.join(r['timeline']) or '-':<18} "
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
