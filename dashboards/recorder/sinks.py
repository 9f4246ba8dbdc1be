"""Where a recording goes: a spawned native viewer, a web viewer served on this machine, an
.rrd file, any combination (:class:`SinkConfig`), and the processes that serve them.

* ``spawn``: the native viewer (the ``rerun`` binary of the installed package), started
  detached with its gRPC server on ``<bind>:viewer_port`` (reused if one already listens);
  the recording streams to it over gRPC.
* ``web``: ``rerun --serve-web --bind <bind>`` started as a child process: it hosts the web
  viewer (HTML + wasm shipped inside the installed ``rerun-sdk`` wheel, nothing fetched from
  the network) on ``http://<bind>:web_port`` and a gRPC proxy on ``web_grpc_port`` that the
  recording streams to. The child is ended by :meth:`SinkProcesses.close`.
* ``rrd_path``: an .rrd file (overwritten), with its footer written on close.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import socket
import subprocess
import threading
import time
from collections import deque
from pathlib import Path

import rerun as rr

from teleop_records.sink_config import SinkConfig

__all__ = ["SinkProcesses", "open_sinks", "rerun_executable", "spawn_viewer",
           "web_command"]


def rerun_executable() -> str:
    """The ``rerun`` binary of the installed rerun-sdk (``RERUN_CLI_PATH`` overrides).

    The ``rerun`` script on PATH is a Python wrapper that runs this binary as a child: a
    process started through it and then terminated would leave the binary running, so the
    binary itself is started here."""
    override = os.environ.get("RERUN_CLI_PATH")
    if override:
        return override
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin is not None:
        binary = Path(spec.origin).with_name("rerun")
        if binary.exists():
            return str(binary)
    found = shutil.which("rerun")
    if found is None:
        raise FileNotFoundError("the rerun executable (rerun-sdk's CLI) is not installed")
    return found


def web_command(config: SinkConfig, inputs: list[str] | None = None) -> list[str]:
    """``rerun [inputs] --serve-web`` bound to ``config.bind`` (no browser is opened)."""
    return [
        rerun_executable(), *(inputs or []), "--serve-web", "--bind", config.bind,
        "--port", str(config.web_grpc_port), "--web-viewer-port", str(config.web_port),
        "--server-memory-limit", config.memory_limit,
    ]


class SinkProcesses:
    """Child processes started for the sinks (the web server); the spawned native viewer is
    detached on purpose: it outlives the recorder, as a viewer should."""

    #: Line the rerun server prints once its web viewer is being served.
    READY_TEXT = "Hosting a web-viewer"

    def __init__(self) -> None:
        self.web: subprocess.Popen | None = None
        self.web_output: deque[str] = deque(maxlen=200)
        self.web_ready = threading.Event()
        self.web_served = False

    def start_web(self, config: SinkConfig, inputs: list[str] | None = None,
                  ready_timeout_s: float = 20.0) -> subprocess.Popen:
        """Start ``rerun --serve-web`` and wait until it serves (its own log line says so);
        its output is drained by a thread into ``web_output``."""
        self.web = subprocess.Popen(
            web_command(config, inputs), stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True, errors="replace",
        )
        threading.Thread(target=self._drain, args=(self.web,), daemon=True).start()
        if not (self.web_ready.wait(ready_timeout_s) and self.web_served):
            self.close()
            raise RuntimeError("rerun --serve-web did not start: "
                               + " | ".join(self.web_output))
        return self.web

    def _drain(self, proc: subprocess.Popen) -> None:
        for line in proc.stdout:
            self.web_output.append(line.rstrip())
            if self.READY_TEXT in line:
                self.web_served = True
                self.web_ready.set()
        if not self.web_ready.is_set():  # exited before serving: wake the waiter
            self.web_ready.set()

    def close(self, timeout_s: float = 5.0) -> None:
        if self.web is not None and self.web.poll() is None:
            self.web.terminate()
            try:
                self.web.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.web.kill()
                self.web.wait(timeout_s)
        self.web = None


def _port_open(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=0.5):
            return True
    except OSError:
        return False


def spawn_viewer(config: SinkConfig, ready_timeout_s: float = 20.0) -> subprocess.Popen | None:
    """Start the native viewer detached (it outlives the recorder), its gRPC server bound to
    ``config.bind``, unless one already listens there; wait until it accepts connections.

    (``rr.spawn`` would bind the viewer's server to all interfaces.)"""
    if _port_open(config.bind, config.viewer_port):
        return None
    proc = subprocess.Popen(
        [rerun_executable(), "--bind", config.bind, "--port", str(config.viewer_port),
         "--memory-limit", config.memory_limit, "--expect-data-soon"],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + ready_timeout_s
    while not _port_open(config.bind, config.viewer_port):
        if proc.poll() is not None:
            raise RuntimeError(f"the rerun viewer exited at start (code {proc.returncode}); "
                               "is there a display?")
        if time.monotonic() > deadline:
            raise RuntimeError(f"the rerun viewer did not listen on {config.bind}:"
                               f"{config.viewer_port} within {ready_timeout_s} s")
        time.sleep(0.05)
    return proc


def open_sinks(rec: rr.RecordingStream, config: SinkConfig) -> SinkProcesses:
    """Attach the sinks of ``config`` to ``rec`` (replacing any it had)."""
    procs = SinkProcesses()
    sinks: list = []
    if config.rrd_path is not None:
        Path(config.rrd_path).parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(config.rrd_path))
    if config.spawn:
        spawn_viewer(config)
        sinks.append(rr.GrpcSink(f"rerun+http://{config.bind}:{config.viewer_port}/proxy"))
    if config.web:
        procs.start_web(config)
        sinks.append(rr.GrpcSink(config.web_grpc_url))
    if sinks:
        rec.set_sinks(*sinks)
    return procs
