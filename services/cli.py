"""The ``teleop`` command line (typer): ``--help`` on every command."""

from __future__ import annotations

import sys

from services.button_priority import raise_for_the_button

raise_for_the_button(sys.argv)  # first: before this module's imports take their CPU

from pathlib import Path  # noqa: E402
from typing import Annotated  # noqa: E402

import typer  # noqa: E402

import teleop_core  # noqa: E402
from services.cli_choices import Clock, Motion, Orientation, Site, Viewer, plain  # noqa: E402


def _flags_show_no_type() -> None:
    """typer 0.29 writes ``<bool>`` in the type column of every flag (``--logs``,
    ``--help``), as if it took a value: a flag's row shows no type."""
    from typer.core import TyperOption

    if getattr(TyperOption, "_teleop_flags", False):
        return
    shown = TyperOption.display_type_rich

    def display_type_rich(self, ctx):
        return None if self.is_flag and not self.count else shown(self, ctx)

    TyperOption.display_type_rich = display_type_rich
    TyperOption._teleop_flags = True


_flags_show_no_type()

app = typer.Typer(
    name="teleop",
    help="Networked force-reflecting teleoperation (master/slave over Zenoh, pybullet, Rerun).",
    no_args_is_help=True,
    add_completion=False,
)

ConfigOpt = Annotated[Path | None, typer.Option("--config", help="TOML configuration file.")]
SetOpt = Annotated[list[str] | None, typer.Option(
    "--set", metavar="SECTION.FIELD=VALUE",
    help="Set one config field (repeatable), after the file and TELEOP__* variables; "
         "values as in TOML, e.g. --set run.rate_hz=500 --set safety.auto_engage=false.")]
MotionOpt = Annotated[Motion | None, typer.Option(
    "--motion", help="The operator's motion (default: the config's run.motion, demo).")]
OrientationOpt = Annotated[Orientation | None, typer.Option(
    "--orientation", help="Orientation error: Euler parameters, or Z-Y-Z angles for the "
                          "Fig. 1 comparison (default: the config's, euler_params).")]
SummaryOpt = Annotated[Path | None, typer.Option("--summary-json", help="Write the summary here.")]


@app.callback()
def _root() -> None:
    """Networked force-reflecting teleoperation."""
    import faulthandler
    import signal

    # A command that seems stuck: `kill -USR1 <pid>` prints every thread's stack to stderr
    # (the process's own: sys.stderr may be a capture without a file descriptor).
    if sys.__stderr__ is not None:
        faulthandler.register(signal.SIGUSR1, file=sys.__stderr__, all_threads=True)


@app.command()
def version() -> None:
    """Print the version of the teleop package."""
    typer.echo(teleop_core.__version__)


def _load(config: Path | None, sets: list[str] | None = None, **overrides):
    """The config: the file, then TELEOP__* variables, then ``--set`` fields, then the
    command's own flags (those given); exit 2 with the field named when it does not fit."""
    from teleop_config.cell import ConfigError, load_config, parse_sets

    try:
        given = {**parse_sets(sets or []),
                 **{k: plain(v) for k, v in overrides.items() if v is not None}}
        return load_config(config, given)
    except ConfigError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None


def _derived(model, field: str, **update):
    """``model`` with ``update``, validated again (teleop_config.cell.with_updates); a value
    from a flag that does not fit is an error naming ``field`` (exit 2)."""
    from pydantic import ValidationError

    from teleop_config.cell import with_updates

    try:
        return with_updates(model, **update)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors())
        typer.echo(f"error: {field}: {problems}", err=True)
        raise typer.Exit(2) from None


@app.command()
def sim(
    config: ConfigOpt = None,
    sets: SetOpt = None,
    motion: MotionOpt = None,
    orientation: OrientationOpt = None,
    summary_json: SummaryOpt = None,
    delay_ticks: Annotated[int | None, typer.Option(help="Cross-site delay (ticks).")] = None,
) -> None:
    """Run the one-process lockstep reference loop and print its summary.

    Exits 1 when a metric is outside its bound, as teleop demo does.
    """
    from services.display import print_summary
    from services.local import run_reference
    from teleop_records.summary import build_summary, check_thresholds, loop_stats, write_summary

    cfg = _load(
        config,
        sets,
        **{
            "run.motion": motion,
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
    failures = check_thresholds(summary)
    if failures:
        typer.echo("FAILED: " + "; ".join(failures), err=True)
        raise typer.Exit(1)


ClockOpt = Annotated[Clock | None, typer.Option(
    "--clock", help="sim: lockstep, deterministic; realtime: the wall clock (default: the "
                    "config's run.clock, sim).")]


RecordOpt = Annotated[Path | None, typer.Option("--record", help="Write a Rerun .rrd here.")]
ViewerOpt = Annotated[Viewer | None, typer.Option(
    "--viewer", help="Watch live: spawn a native Rerun viewer, or serve the web viewer on "
                     "localhost (default: none).")]


def _with_recording(cfg, record: Path | None, viewer: str | None, default_dir: bool):
    """Recorder sinks from the flags; ``teleop demo`` records into runs/<time>-<motion>/
    by default."""
    import time
    import uuid

    from services.procs.recorder_cells import other_cells_problem

    problem = other_cells_problem(cfg)
    if problem is not None:
        typer.echo(f"error: invalid configuration:\n  {problem}", err=True)
        raise typer.Exit(2)
    viewer = plain(viewer)
    if viewer not in (None, "spawn", "web"):
        typer.echo(f"error: --viewer: expected spawn or web, got {viewer!r}", err=True)
        raise typer.Exit(2)
    run_dir = None
    if record is None and default_dir:
        run_dir = Path("runs") / f"{time.strftime('%Y%m%d-%H%M%S')}-{cfg.run.motion}"
        record = run_dir / "recording.rrd"
    sinks = _derived(cfg.recorder.sinks, "recorder.sinks (--record, --viewer)",
                     rrd_path=None if record is None else str(record),
                     spawn=viewer == "spawn", web=viewer == "web")
    recorder = _derived(cfg.recorder, "recorder", sinks=sinks,
                        recording_id=cfg.recorder.recording_id or uuid.uuid4().hex)
    return _derived(cfg, "recorder", recorder=recorder), run_dir


def _networked(cfg, summary_json: Path | None, echo_logs: bool) -> None:
    from rich.progress import Progress

    from services.display import print_summary
    from services.orchestrator import run_cell
    from teleop_records.summary import build_summary, check_thresholds, write_summary

    echo = typer.echo if echo_logs else None
    with Progress(transient=True) as progress:
        task = progress.add_task(f"{cfg.run.motion} ({cfg.run.clock})", total=None)

        def on_progress(done: int, total: int) -> None:
            progress.update(task, completed=done, total=total)

        def on_start(hub: str) -> None:
            # soft_wrap: lines to copy, never broken at the terminal's width
            progress.console.print(f"live view: teleop status --connect {hub} "
                                   f"--prefix {cfg.transport.prefix} --cell {cfg.cell}",
                                   soft_wrap=True, highlight=False)
            if cfg.recorder.sinks.web:
                progress.console.print(f"live viewer: {cfg.recorder.sinks.web_url}",
                                       soft_wrap=True, highlight=False)

        run = run_cell(cfg, echo=echo, on_progress=on_progress, on_start=on_start)
    loops = {name: final.get("loop", {}) for name, final in sorted(run.finals.items())}
    rejected = {name: final.get("rejected", {}) for name, final in sorted(run.finals.items())}
    summary = build_summary(run.records, cfg, loops, rejected)
    print_summary(summary)
    typer.echo(f"{run.records.n} ticks in {run.wall_s:.1f} s wall; exit codes {run.exit_codes}")
    if summary_json is not None:
        Path(summary_json).parent.mkdir(parents=True, exist_ok=True)
        write_summary(summary, summary_json)
    problems = [] if run.ok else [f"processes: {run.exit_codes}, complete: {run.complete}"]
    problems += check_thresholds(summary)
    if problems:
        if not run.ok:
            for name, lines in run.logs.items():
                for line in lines[-20:]:
                    typer.echo(f"[{name}] {line}", err=True)
        typer.echo("FAILED: " + "; ".join(problems), err=True)
        from services.diagnose import explain
        from services.procs.realtime import rt_budget

        for line in explain(run.finals, run.rows, run.records.n, cfg.run.clock,
                            len(run.records.transitions), rt_budget()):
            typer.echo(f"  {line}", err=True)
        raise typer.Exit(1)


@app.command()
def demo(
    config: ConfigOpt = None,
    sets: SetOpt = None,
    clock: ClockOpt = None,
    motion: MotionOpt = None,
    summary_json: SummaryOpt = None,
    logs: Annotated[bool, typer.Option("--logs", help="Stream the services' logs.")] = False,
    record: RecordOpt = None,
    viewer: ViewerOpt = None,
    no_record: Annotated[bool, typer.Option("--no-record", help="Do not record.")] = False,
) -> None:
    """The main job: four processes over Zenoh run the demo motion and print its summary.

    Free space, wall contact, let go; lockstep by default. Exits non-zero when a process
    fails or a metric is outside its bound.
    """
    cfg = _load(config, sets, **{"run.clock": clock, "run.motion": motion})
    cfg, run_dir = _with_recording(cfg, record, viewer, default_dir=not no_record)
    if run_dir is not None and summary_json is None:
        summary_json = run_dir / "summary.json"
    try:
        _networked(cfg, summary_json, logs)
    finally:  # on failure too: what was written, and the viewer kept for a look
        _written(cfg, summary_json)
        if cfg.recorder.sinks.web:
            _keep_serving(cfg.recorder.sinks)


def _written(cfg, summary_json: Path | None) -> None:
    rrd = cfg.recorder.sinks.rrd_path
    if summary_json is not None and Path(summary_json).exists():
        typer.echo(f"summary: {summary_json}")
    if rrd and Path(rrd).exists():
        typer.echo(f"recording: {rrd} (teleop replay / teleop report {rrd})")


def _keep_serving(sinks) -> None:
    """After a run with ``--viewer web``: serve its recording at the same address until
    Ctrl-C (the live server ended with the recorder)."""
    from dashboards.report import replay

    rrd = sinks.rrd_path
    if not rrd or not Path(rrd).exists():
        typer.echo("the live web viewer ended with the run (nothing recorded to serve)")
        return
    typer.echo("the run is over; serving its recording until Ctrl-C")
    try:
        replay(rrd, web=True, web_port=sinks.web_port, grpc_port=sinks.web_grpc_port,
               wait=True)
    except KeyboardInterrupt:
        pass


@app.command()
def up(
    config: ConfigOpt = None,
    sets: SetOpt = None,
    clock: ClockOpt = None,
    motion: MotionOpt = None,
    summary_json: SummaryOpt = None,
    record: RecordOpt = None,
    viewer: ViewerOpt = None,
    site: Annotated[Site | None, typer.Option(
        "--site", help="Start one site of a two-site cell: its router and its two services "
                       "(the config's sites.operator / sites.remote tables).")] = None,
) -> None:
    """Start the four services as separate OS processes on loopback and stream their logs.

    No router; all are stopped on Ctrl-C or when one dies. With --site: only that site's
    router and two services, as the config's sites.operator and sites.remote tables say
    (two terminals or two machines, one cell file).
    """
    cfg = _load(config, sets, **{"run.clock": clock, "run.motion": motion})
    if site is not None:
        from services.deployment.sites import run_site

        raise typer.Exit(run_site(cfg, plain(site), echo=typer.echo))
    cfg, _ = _with_recording(cfg, record, viewer, default_dir=False)
    _networked(cfg, summary_json, echo_logs=True)


@app.command("run")
def run_one(
    name: Annotated[
        str, typer.Argument(help="master | slave | master-hw | slave-hw | recorder | router")
    ],
    config: ConfigOpt = None,
    sets: SetOpt = None,
    clock: ClockOpt = None,
    router_name: Annotated[str | None, typer.Option(
        "--name", help="router: presence name (default $TELEOP_ROUTER_NAME or router).")] = None,
    listen: Annotated[list[str] | None, typer.Option(
        "--listen", help="router: listen endpoint (repeatable); replaces transport.listen.")]
    = None,
    certs: Annotated[Path | None, typer.Option(
        "--certs", help="router: certificate directory (teleop certs init): TLS + mTLS.")]
    = None,
    no_acl: Annotated[bool, typer.Option(
        "--no-acl", help="router, with --certs: no access control.")] = False,
    cells: Annotated[list[str] | None, typer.Option(
        "--cell", help="router, with --certs: cells the access policy covers (repeatable).")]
    = None,
) -> None:
    """Run one service (for a deployment on several machines), or a Zenoh router."""
    router_only = {"--name": router_name, "--listen": listen, "--certs": certs,
                   "--no-acl": no_acl or None, "--cell": cells}
    given = [flag for flag, value in router_only.items() if value is not None]
    if name != "router" and given:
        typer.echo(f"error: {', '.join(given)}: only for 'teleop run router'", err=True)
        raise typer.Exit(2)
    cfg = _load(config, sets, **{"run.clock": clock})
    if name == "router":
        import logging

        from services.router import main as router_main

        if certs is not None and not certs.is_dir():
            typer.echo(f"error: --certs: {certs} is not a directory (teleop certs init DIR)",
                       err=True)
            raise typer.Exit(2)
        logging.basicConfig(level=logging.INFO, format="%(levelname)s router: %(message)s")
        try:
            code = router_main(cfg, name=router_name, listen=listen, certs_dir=certs,
                               acl=not no_acl, cells=cells)
        except ValueError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from None
        raise typer.Exit(code)
    from services.run import run_service

    try:
        code = run_service(name, cfg)
    except ValueError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(2) from None
    raise typer.Exit(code)


def _mount_extensions() -> None:
    from dashboards.cli import register
    from services.scenario.cli import scenario_app
    from services.security.cli import acl_app, certs_app

    register(app)
    app.add_typer(scenario_app, name="scenario")
    app.add_typer(certs_app, name="certs")
    app.add_typer(acl_app, name="acl")


_mount_extensions()

@app.command()
def bench(
    quick: Annotated[bool, typer.Option("--quick", help="Shorter runs (~4 min).")] = False,
    json_path: Annotated[Path | None, typer.Option("--json", help="Write the results.")] = None,
    only: Annotated[list[str] | None, typer.Option("--only", help="A group or entry.")] = None,
    repeat: Annotated[int, typer.Option("--repeat", help="Runs; medians and ranges.")] = 1,
) -> None:
    """Run the benchmarks against their targets (the groups: docs/performance.md)."""
    from services.bench.cli import bench_command

    raise typer.Exit(bench_command(quick=quick, json_path=json_path, only=only, repeat=repeat))


@app.command()
def tune(
    config: ConfigOpt = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the report as JSON.")] = False,
    samples: Annotated[int, typer.Option(min=1, help="Slave configurations for σ.")] = 200,
) -> None:
    """Gain selection: stability relation, σ over the workspace, limit cycles, delay margin."""
    from services.tune.command import tune_command

    raise typer.Exit(tune_command(config, json_out=json_out, samples=samples))


ConnectOpt = Annotated[list[str] | None, typer.Option(
    "--connect", help="Endpoint of the cell's router or of any of its peers (repeatable), "
                      "e.g. tcp/127.0.0.1:7447; default: the config's.")]
PrefixOpt = Annotated[str | None, typer.Option(
    "--prefix", help="Key prefix of the cell (default: transport.prefix).")]
CellOpt = Annotated[str | None, typer.Option("--cell", help="Cell name (default: the config's).")]


def _attached(config, sets, connect, prefix, cell):
    """The config of a running cell to attach to (``--connect``, ``--prefix``, ``--cell``)."""
    from services.deployment.topology import for_cell

    cfg = _load(config, sets, **{"transport.prefix": prefix})
    if cell is not None:
        cfg = for_cell(cfg, cell)
    if connect:
        transport = _derived(cfg.transport, "--connect", mode="peer", connect=connect,
                             listen=[])
        cfg = cfg.model_copy(update={"transport": transport})
    return cfg


@app.command()
def status(
    config: ConfigOpt = None,
    sets: SetOpt = None,
    connect: ConnectOpt = None,
    prefix: PrefixOpt = None,
    cell: CellOpt = None,
    seconds: Annotated[float | None, typer.Option(
        "--seconds", min=0.1, help="Print one snapshot after this long and exit "
                                    "(default: a live view until Ctrl-C).")] = None,
    json_out: Annotated[bool, typer.Option(
        "--json", help="One snapshot as JSON (after --seconds, default 3).")] = False,
) -> None:
    """A live view of a running cell: per service its tick, loop rate, misses, safety state,
    peer-pose age, rejections and CPU, from the telemetry the services publish."""
    from services.status import watch

    cfg = _attached(config, sets, connect, prefix, cell)
    if json_out and seconds is None:
        seconds = 3.0
    raise typer.Exit(watch(cfg, seconds=seconds, as_json=json_out, echo=typer.echo))


@app.command()
def estop(
    clear: Annotated[bool, typer.Option(
        "--clear", help="Release the stop (accepted once both arms are at rest).")] = False,
    config: ConfigOpt = None,
    sets: SetOpt = None,
    connect: ConnectOpt = None,
    prefix: PrefixOpt = None,
    cell: CellOpt = None,
    timeout_s: Annotated[float, typer.Option(
        "--timeout-s", min=0.1, max=600.0,
        help="How long to wait for both hardware services to acknowledge.")] = 3.0,
    reason: Annotated[str, typer.Option(
        "--reason", help="Logged by the hardware services (at most 256 characters).")
    ] = "teleop estop",
) -> None:
    """Press the cell's emergency stop (both arms held, latched), or clear it: exit 0 once
    both hardware services acknowledge, 1 naming the one that did not and why."""
    from services.estop_button import estop_command

    if len(reason) > 256:
        raise typer.BadParameter(f"at most 256 characters, got {len(reason)}",
                                 param_hint="--reason")
    cfg = _attached(config, sets, connect, prefix, cell)
    raise typer.Exit(estop_command(cfg, clear=clear, timeout_s=timeout_s, reason=reason,
                                   echo=typer.echo))


config_app = typer.Typer(help="Configuration.", no_args_is_help=True)
app.add_typer(config_app, name="config")


@config_app.command("show")
def config_show(
    config: ConfigOpt = None,
    sets: SetOpt = None,
    json_out: Annotated[bool, typer.Option("--json", help="JSON instead of TOML.")] = False,
) -> None:
    """Print the effective configuration (file, then TELEOP__* environment, then --set) as
    TOML that --config reads back."""
    import json

    from teleop_config.toml import dumps

    cfg = _load(config, sets)
    typer.echo(json.dumps(cfg.model_dump(mode="json"), indent=2) if json_out else dumps(cfg),
               nl=json_out)


if __name__ == "__main__":  # pragma: no cover
    app()
