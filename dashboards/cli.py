"""``teleop replay`` and ``teleop report``: commands that ``services/cli.py`` mounts on its
typer app with :func:`register` (imports are lazy: ``teleop --help`` stays fast)."""

from __future__ import annotations

import signal
from pathlib import Path
from typing import Annotated

import typer

__all__ = ["register", "replay_command", "report_command"]


def replay_command(
    file: Annotated[Path, typer.Argument(help="Recording (.rrd) to open.")],
    web: Annotated[bool, typer.Option(
        "--web", help="Serve the bundled web viewer on 127.0.0.1 instead of the native one.")]
    = False,
    web_port: Annotated[int, typer.Option(help="HTTP port of the web viewer.")] = 9090,
    grpc_port: Annotated[int, typer.Option(help="gRPC port the web viewer reads from.")]
    = 9877,
) -> None:
    """Open a recording in the Rerun viewer (native, or web on localhost)."""
    import os
    import sys

    from dashboards.report import replay

    if not web and sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        typer.echo(f"error: no display here (DISPLAY and WAYLAND_DISPLAY are unset) for the "
                   f"native viewer: use teleop replay {file} --web, then open "
                   f"http://127.0.0.1:{web_port} in a browser", err=True)
        raise typer.Exit(2)
    try:
        proc = replay(file, web, web_port=web_port, grpc_port=grpc_port, wait=True)
    except (FileNotFoundError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    code = proc.returncode or 0
    # Ended by the Ctrl-C / SIGTERM that stopped us: a requested stop, not a failure.
    raise typer.Exit(0 if code in (-signal.SIGINT, -signal.SIGTERM) else code)


def report_command(
    path: Annotated[Path, typer.Argument(help="A recording (.rrd) or a run directory.")],
    out_dir: Annotated[Path | None, typer.Option(
        "--out", help="Directory for the report (default: report/ in the run's folder, "
                      "beside the recording).")] = None,
) -> None:
    """Summary metrics and plots computed from a recording; writes PNGs, report.md/.html."""
    from dashboards.report import report
    from teleop_records.summary import THRESHOLDS

    if out_dir is None:
        out_dir = (path if path.is_dir() else path.parent) / "report"

    try:
        result = report(path, out_dir)
    except (FileNotFoundError, ValueError) as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    v = result.summary["verdict"]
    applies = v["source"] != "scenario"
    for name, value in result.summary["metrics"].items():
        typer.echo(f"{name:28s} {value}" + ("" if applies or name not in THRESHOLDS
                                             else "  (demo bound: n/a)"))
    failed = [i["name"] for i in v["items"] if i["verdict"] in ("FAIL", "XPASS")]
    typer.echo(f"verdict: {'PASSED' if v['passed'] else 'FAILED'} ({v['source']}"
               + (f" {v['name']}" if v["source"] == "scenario" else "")
               + (f"; failed: {', '.join(failed)}" if failed else "") + ")")
    typer.echo(f"report: {result.html} ({len(result.images)} plots)")


def register(app: typer.Typer) -> None:
    """Add ``replay`` and ``report`` to ``app``."""
    app.command("replay")(replay_command)
    app.command("report")(report_command)
