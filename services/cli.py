"""The ``teleop`` command line (typer): ``--help`` on every command."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

import teleop_core

app = typer.Typer(
    name="teleop",
    help="Networked force-reflecting teleoperation (master/slave over Zenoh, pybullet, Rerun).",
    no_args_is_help=True,
    add_completion=False,
)

ConfigOpt = Annotated[Path | None, typer.Option("--config", help="TOML configuration file.")]
ScenarioOpt = Annotated[str | None, typer.Option("--scenario", help="Operator scenario name.")]
OrientationOpt = Annotated[
    str | None,
    typer.Option("--orientation", help="euler_params (default) or euler_zyz (Fig. 1 comparison)."),
]
SummaryOpt = Annotated[Path | None, typer.Option("--summary-json", help="Write the summary here.")]


@app.callback()
def _root() -> None:
    """Networked force-reflecting teleoperation."""


@app.command()
def version() -> None:
    """Print the version of the teleop package."""
    typer.echo(teleop_core.__version__)


def _load(config: Path | None, **overrides):
    from services.config import ConfigError, load_config

    try:
        return load_config(config, {k: v for k, v in overrides.items() if v is not None})
    except ConfigError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


@app.command()
def sim(
    config: ConfigOpt = None,
    scenario: ScenarioOpt = None,
    orientation: OrientationOpt = None,
    summary_json: SummaryOpt = None,
    delay_ticks: Annotated[int | None, typer.Option(help="Cross-site delay (ticks).")] = None,
) -> None:
    """Run the one-process lockstep reference loop and print its summary."""
    from services.display import print_summary
    from services.local import run_reference
    from services.summary import build_summary, loop_stats, write_summary

    cfg = _load(
        config,
        **{
            "run.scenario": scenario,
            "control.orientation": orientation,
            "run.delay_ticks": delay_ticks,
        },
    )
    run = run_reference(cfg)
    loops = {name: loop_stats(name, ns) for name, ns in run.compute_ns.items()}
    summary = build_summary(run.records, cfg, loops)
    print_summary(summary)
    typer.echo(f"{run.records.n} ticks in {run.wall_s:.2f} s wall "
               f"({run.records.n / 1000.0 / run.wall_s:.1f}x real time)")
    if summary_json is not None:
        write_summary(summary, summary_json)


@app.command()
def demo(
    config: ConfigOpt = None,
    summary_json: SummaryOpt = None,
) -> None:
    """The main job: the default scripted scenario (free space, wall contact, let go)."""
    from services.display import print_summary
    from services.local import run_reference
    from services.summary import build_summary, check_thresholds, loop_stats, write_summary

    cfg = _load(config)
    run = run_reference(cfg)
    loops = {name: loop_stats(name, ns) for name, ns in run.compute_ns.items()}
    summary = build_summary(run.records, cfg, loops)
    print_summary(summary)
    if summary_json is not None:
        write_summary(summary, summary_json)
    failures = check_thresholds(summary)
    if failures:
        typer.echo("FAILED: " + "; ".join(failures), err=True)
        raise typer.Exit(1)


if __name__ == "__main__":  # pragma: no cover
    app()
