"""Start, watch and stop the processes of a deployment on this machine.

Every process is ``[*prefix_cmd, python, -m, ...]``: with an empty prefix it runs here, with
``("ip", "netns", "exec", NS)`` it runs on the namespace's "host" (``ip netns exec`` execs the
command, so the child's pid is the Python process itself and signals reach it directly).
Output (stdout and stderr) is kept per process and can be echoed with a name prefix.
:func:`spawn` is the one way a service process is started: the deployments here, and
``services.orchestrator.run_cell`` (``teleop demo``/``up``, the tests) with
:func:`service_argv`.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "Proc",
    "router_argv",
    "service_argv",
    "spawn",
    "stop_all",
    "wait_all",
    "write_config",
]


def service_argv(name: str, config_path: str | Path) -> list[str]:
    """``python -m services.run NAME --config FILE`` (what ``teleop run NAME`` runs)."""
    return [sys.executable, "-m", "services.run", name, "--config", str(config_path)]


def router_argv(config_path: str | Path, name: str = "router") -> list[str]:
    """``python -m services.router --config FILE --name NAME``."""
    return [sys.executable, "-m", "services.router", "--config", str(config_path),
            "--name", name]


def write_config(path: str | Path, config) -> Path:
    """Write a :class:`~teleop_config.cell.CellConfig` as JSON (``load_config`` reads it back)."""
    target = Path(path)
    target.write_text(json.dumps(config.model_dump(mode="json"), indent=1))
    return target


@dataclass
class Proc:
    """One child process and its output lines."""

    name: str
    popen: subprocess.Popen
    lines: list[str] = field(default_factory=list)
    _cond: threading.Condition = field(default_factory=threading.Condition)
    _terminated: bool = False

    @property
    def pid(self) -> int:
        return self.popen.pid

    def poll(self) -> int | None:
        return self.popen.poll()

    def wait_line(self, text: str, timeout: float) -> bool:
        """Block until an output line contains ``text``; False on timeout or exit."""
        def seen() -> bool:
            return any(text in line for line in self.lines) or self.popen.poll() is not None

        with self._cond:
            self._cond.wait_for(seen, timeout)
            return any(text in line for line in self.lines)

    def terminate(self) -> None:
        """SIGTERM, once: a second one could hit the interpreter's shutdown, where Python has
        restored the default handler, and kill a process that was stopping cleanly."""
        if not self._terminated and self.popen.poll() is None:
            self._terminated = True
            self.popen.terminate()

    def stop(self, timeout: float = 5.0) -> int:
        """SIGTERM, then SIGKILL after ``timeout``; the exit code."""
        self.terminate()
        try:
            return self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            return self.popen.wait()

    def tail(self, n: int = 20) -> list[str]:
        return [f"[{self.name}] {line}" for line in self.lines[-n:]]


def _pump(proc: Proc, echo: Callable[[str], None] | None) -> None:
    for line in iter(proc.popen.stdout.readline, ""):
        line = line.rstrip("\n")
        with proc._cond:
            proc.lines.append(line)
            proc._cond.notify_all()
        if echo is not None:
            echo(f"[{proc.name}] {line}")
    with proc._cond:
        proc._cond.notify_all()


def spawn(name: str, argv: Sequence[str], *, prefix_cmd: Sequence[str] = (),
          echo: Callable[[str], None] | None = None, env: dict | None = None) -> Proc:
    """Start ``[*prefix_cmd, *argv]`` with merged output captured line by line."""
    full_env = dict(os.environ, PYTHONUNBUFFERED="1", **(env or {}))
    popen = subprocess.Popen([*prefix_cmd, *argv], stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, env=full_env)
    proc = Proc(name, popen)
    threading.Thread(target=_pump, args=(proc, echo), daemon=True).start()
    return proc


def wait_all(procs: Sequence[Proc], timeout: float) -> bool:
    """Until every process has exited (True) or ``timeout`` passed (False); a process that
    fails (exit code > 0) stops the wait early (False)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        codes = [p.poll() for p in procs]
        if all(c is not None for c in codes):
            return True
        if any(c is not None and c > 0 for c in codes):
            return False
        time.sleep(0.05)
    return False


def stop_all(procs: Sequence[Proc], timeout: float = 5.0) -> dict[str, int]:
    """SIGTERM to all at once, then wait (SIGKILL stragglers); exit codes by name."""
    for p in procs:
        p.terminate()
    return {p.name: p.stop(timeout) for p in procs}
