"""The ``teleop`` command line (typer)."""

from __future__ import annotations

import typer

import teleop_core

app = typer.Typer(
    name="teleop",
    help="Networked force-reflecting teleoperation (master/slave over Zenoh, pybullet, Rerun).",
    no_args_is_help=True,
    add_completion=False,
)


@app.callback()
def _root() -> None:
    """Networked force-reflecting teleoperation."""


@app.command()
def version() -> None:
    """Print the version of the teleop package."""
    typer.echo(teleop_core.__version__)


if __name__ == "__main__":  # pragma: no cover
    app()
