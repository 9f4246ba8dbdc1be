"""``report``: the summary and plots of a run, computed from its recording alone; ``replay``:
open a recording in the native viewer or serve it on the local web viewer.

The report reads the .rrd back (:mod:`dashboards.readback`), rebuilds the run's
configuration from ``/run/config``, recomputes the summary with
``teleop_records.summary.build_summary`` (the same function the run printed its summary with, so
the metrics agree), and writes into ``out_dir``: ``summary.json``, PNG plots
(``tracking_error``, ``forces``, ``orientation_error``, ``loop_timing`` and ``lyapunov``
when recorded) and ``report.md`` / ``report.html`` embedding them. Their verdict is the one
the run's command gave (:mod:`dashboards.verdict`): a scenario's assertions (the demo's
bounds then show as n/a), else the demo's bounds.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dashboards import plots
from dashboards.page import write_pages
from dashboards.readback import Recording, check_rrd_header, load_recording
from dashboards.recorder.sinks import SinkProcesses, rerun_executable
from dashboards.verdict import find_scenario, verdict
from teleop_records.sink_config import SinkConfig
from teleop_records.summary import build_summary, loop_stats, metrics_context, write_summary

__all__ = ["Report", "find_rrd", "replay", "report"]


@dataclass(frozen=True)
class Report:
    summary: dict
    images: list[Path]
    markdown: Path
    html: Path
    summary_json: Path


def find_rrd(path: str | Path) -> Path:
    """``path`` itself if it is a file, else the one .rrd in the run directory ``path``
    (``recording.rrd`` if there are several)."""
    path = Path(path)
    if path.is_file():
        return path
    if not path.is_dir():
        raise FileNotFoundError(f"path: {path} is neither an .rrd file nor a run directory")
    found = sorted(path.glob("*.rrd"))
    if len(found) == 1:
        return found[0]
    preferred = path / "recording.rrd"
    if preferred in found:
        return preferred
    raise FileNotFoundError(f"path: {path} holds {len(found)} .rrd files, expected one "
                            "(or recording.rrd)")


def _loops(recording: Recording) -> dict:
    out = {}
    for name, series in sorted(recording.loops.items()):
        compute = series.get("compute_us", (None, np.zeros(0)))[1] * 1e3
        period = series.get("period_us", (None, None))[1]
        out[name] = loop_stats(name, compute, None if period is None else period * 1e3)
    return out


def _rejected(recording: Recording) -> dict:
    out: dict[str, dict[str, int]] = {}
    for row in recording.rejections:
        out.setdefault(row["service"], {})[row["reason"]] = int(row["count"])
    return out


def report(path_rrd_or_run_dir: str | Path, out_dir: str | Path, config=None,
           scenario: dict | None = None) -> Report:
    """Write the report of one recording into ``out_dir`` (created); see the module doc.
    ``config`` overrides the configuration stored in the recording. ``scenario`` (a
    scenario result's JSON; default: ``scenario.json`` beside the recording) makes the
    scenario's assertions the verdict (:mod:`dashboards.verdict`)."""
    rrd = find_rrd(path_rrd_or_run_dir)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    recording = load_recording(rrd)
    if config is None:
        try:
            config = recording.config()
        except ValueError as exc:  # pydantic's ValidationError too
            raise ValueError(f"{rrd}: the recorded /run/config is not a valid configuration "
                             f"(another version?): {exc}") from None
    if config is None:
        raise ValueError(f"{rrd}: no /run/config in the recording; pass config=")
    rec = recording.records
    summary = build_summary(rec, config, _loops(recording), _rejected(recording))
    if scenario is None:
        scenario = find_scenario(rrd)
    summary["verdict"] = verdict(summary, scenario)
    events = (scenario or {}).get("events") or []  # the fault windows, shaded in the plots
    summary_json = out / "summary.json"
    write_summary(summary, summary_json)
    period = 1.0 / config.run.rate_hz
    images = [
        plots.plot_tracking_error(rec, period, out / "tracking_error.png", events),
        plots.plot_forces(rec, period, metrics_context(config).force_scale,
                          out / "forces.png", events),
        plots.plot_orientation_error(rec, period, out / "orientation_error.png", events),
    ]
    timing = plots.plot_loop_timing(recording.loops, out / "loop_timing.png", period,
                                    config.run.clock)
    if timing is not None:
        images.append(timing)
    if recording.lyapunov is not None:
        images.append(plots.plot_lyapunov(*recording.lyapunov, period, out / "lyapunov.png",
                                          rec))
    info = {"recording": str(rrd), "application_id": recording.application_id,
            "recording_id": recording.recording_id,
            "gaps": f"{len(recording.gaps)} ({sum(n for _, n in recording.gaps)})"}
    md, page = write_pages(out, summary, info, images)
    return Report(summary, images, md, page, summary_json)


def replay(
    file: str | Path, web: bool = False, *, web_port: int = 9090, grpc_port: int = 9877,
    wait: bool = True,
) -> subprocess.Popen:
    """Open ``file`` in the native viewer, or (``web``) serve it with the web viewer bundled in
    rerun-sdk on ``http://127.0.0.1:web_port`` (loopback only; no browser is opened).

    With ``wait`` (the CLI), blocks until the viewer or server exits (Ctrl-C or SIGTERM
    ends it); otherwise returns the running process, which the caller must end."""
    file = Path(file)
    if not file.is_file():
        raise FileNotFoundError(f"file: {file} does not exist")
    check_rrd_header(file)  # ValueError: the viewer would only say it cannot decode it
    # With ``wait``, SIGTERM and SIGINT are ours from before the child starts: a signal that
    # arrives right after "web viewer: ..." is printed must end the server too, not orphan
    # it. SIGINT explicitly: a process started in the background by a non-interactive shell
    # inherits it ignored (Python then installs no KeyboardInterrupt), and `teleop demo
    # --viewer web &` served on after Ctrl-C was sent to it.
    main = wait and threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _interrupt) if main else None
    previous_int = signal.signal(signal.SIGINT, _interrupt) if main else None
    proc = None
    try:
        if web:
            sinks = SinkConfig(web=True, web_port=web_port, web_grpc_port=grpc_port)
            proc = SinkProcesses().start_web(sinks)
            try:
                stream_file(file, sinks.web_grpc_url)
            except BaseException:
                _end(proc)  # not left serving nothing
                raise
            print(f"web viewer: {sinks.web_url}", flush=True)
        else:
            proc = subprocess.Popen([rerun_executable(), str(file)], stdin=subprocess.DEVNULL)
        if wait:
            proc.wait()
    except KeyboardInterrupt:
        pass
    finally:
        if main:
            signal.signal(signal.SIGTERM, previous)
            signal.signal(signal.SIGINT, previous_int)
        if wait and proc is not None:
            _end(proc)
    return proc


def stream_file(file: Path, grpc_url: str, timeout_s: float = 120.0) -> None:
    """Send the recording ``file`` into a running server's gRPC proxy under the file's own
    ids (:mod:`dashboards.stream`), from a child process: the SDK's gRPC client then never
    lives in the process that serves, which must end at once on Ctrl-C.

    Serving the file this way instead of ``rerun FILE --serve-web`` keeps the idle server at
    0.0 cores: given the file on its command line (or on stdin), rerun 0.41's server keeps
    one thread busy (0.65-0.85 cores) as long as it serves, browser or not
    (docs/recording.md)."""
    subprocess.run([sys.executable, "-m", "dashboards.stream", str(file), grpc_url],
                   check=True, timeout=timeout_s, stdin=subprocess.DEVNULL)


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def _end(proc: subprocess.Popen) -> None:
    """End the viewer or server if it still runs (the default SIGTERM action would leave the
    ``rerun`` child serving, orphaned)."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)
