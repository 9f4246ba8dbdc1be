"""compose.yaml driven from a test: the compose command of this machine, the engine check,
and :class:`ComposeStack`, one compose project of the file with an override file of
environment variables (tests/system/test_compose.py runs it; docs/deployment.md, "What the tests
check").
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
import uuid
from pathlib import Path

from services.deployment.collect import Collector, CollectorProcess, telemetry_pattern
from services.deployment.launch import Proc, spawn, write_config
from services.deployment.topology import client_of
from teleop_config.cell import load_config

ROOT = Path(__file__).resolve().parents[2]
SERVICES = ("master-hw", "master", "slave", "slave-hw")
ROUTERS = ("router", "operator-router", "remote-router")
#: site -> (its network in compose.yaml, its router service, the side it collects, config)
SITES = {"op": ("operator_site", "operator-router", "master", "operator.toml"),
         "rm": ("remote_site", "remote-router", "slave", "remote.toml")}
PORT = 7447
#: Profile "two-cells" of compose.yaml: cell1's services and the recorder of both cells.
CELL1 = tuple(f"{name}-cell1" for name in SERVICES)
CELLS_RECORDER = "recorder-cells"


def _answers(cmd: list[str]) -> bool:
    try:
        return subprocess.run(cmd, capture_output=True, timeout=30).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def compose_command() -> list[str] | None:
    """``docker compose`` (v2 plugin) if there, else ``docker-compose`` (v1), else None."""
    if shutil.which("docker") and _answers(["docker", "compose", "version"]):
        return ["docker", "compose"]
    return ["docker-compose"] if shutil.which("docker-compose") else None


def engine_answers() -> bool:
    return shutil.which("docker") is not None and _answers(["docker", "info"])


def run_checked(cmd: list[str], timeout: float, env: dict | None = None) -> str:
    """Run ``cmd``; its output; AssertionError with the output when it fails."""
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env,
                          cwd=ROOT)
    assert done.returncode == 0, f"{' '.join(cmd)}: exit {done.returncode}\n" \
                                 f"{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done.stdout


def clean_environment(**extra: str) -> dict[str, str]:
    """This process's environment without TELEOP*/COMPOSE* settings of the user's, plus
    ``extra``: compose.yaml's own defaults then hold."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("TELEOP", "COMPOSE_", "IMPAIR_"))}
    return {**env, **extra}


class ComposeStack:
    """One compose project of compose.yaml (a name of its own), with an override file that
    sets environment variables on every teleop service. The deployment interface of
    tests/support/twosite_checks.py: :meth:`start`, :meth:`stop_router`, :meth:`start_router`,
    :meth:`logs`; :meth:`close` stops everything, :meth:`down` removes it. ``recorder``:
    with profile "recorder"; ``two_cells``: with profile "two-cells" (cell1's services
    too, and the recorder of both cells instead)."""

    def __init__(self, image: str, workdir: Path, environment: dict[str, str], *,
                 recorder: bool = False, two_cells: bool = False) -> None:
        self.image, self.dir = image, workdir
        self.recorder = CELLS_RECORDER if two_cells else "recorder" if recorder else None
        self.services = (*SERVICES, *CELL1) if two_cells else SERVICES
        tag = uuid.uuid4().hex[:10]
        self.project = f"teleop-test-{tag}"
        self.recording_id = f"compose-{tag}"
        self.recordings = workdir / "recordings"
        self.recordings.mkdir()
        # One prefix of this run for every process (the networks are the project's own too).
        environment = {"TELEOP__TRANSPORT__PREFIX": f"test-{tag}", **environment}
        override = workdir / "override.yaml"  # JSON is YAML
        override.write_text(json.dumps({"services": {
            name: {"environment": environment}
            for name in (*ROUTERS, *SERVICES, *CELL1, "recorder", CELLS_RECORDER)
        }}, indent=1))
        self.env = clean_environment(TELEOP_IMAGE=image,
                                     TELEOP_RECORDINGS=str(self.recordings),
                                     TELEOP_RECORDING_ID=self.recording_id)
        self.cmd = [*compose_command(), "-p", self.project, "--project-directory", str(ROOT),
                    "-f", str(ROOT / "compose.yaml"), "-f", str(override)]
        if recorder:
            self.cmd += ["--profile", "recorder"]
        if two_cells:
            self.cmd += ["--profile", "two-cells"]
        # What every service of the cell loads (the same prefix, cell and run for all).
        svc_env = {k: v for k, v in environment.items() if k.startswith("TELEOP__")}
        svc_env["TELEOP__RECORDER__RECORDING_ID"] = self.recording_id
        self.config = load_config(ROOT / "deploy" / "operator.toml", environ=svc_env)
        self.collector: Collector | None = None
        self._collectors: list[CollectorProcess] = []
        self._collector_names: list[str] = []

    # -- compose -------------------------------------------------------------------------
    def compose(self, *args: str, timeout: float = 120) -> str:
        return run_checked([*self.cmd, *args], timeout=timeout, env=self.env)

    def container(self, service: str) -> str:
        cid = self.compose("ps", "-a", "-q", service).strip()
        assert cid, f"no container of {service}"
        return cid

    def follow(self, service: str, since: float | None = None) -> Proc:
        """``docker logs -f`` of the service's container (from ``since``, a Unix time)."""
        argv = ["docker", "logs", "-f"]
        if since is not None:
            argv += ["--since", f"{since:.3f}"]
        return spawn(service, [*argv, self.container(service)])

    def _up(self, *services: str, ready: str | None = None, timeout: float = 60) -> None:
        since = time.time() - 1.0
        self.compose("up", "-d", "--no-build", *services, timeout=timeout)
        if ready is not None:
            for service in services:
                log = self.follow(service, since)
                try:
                    assert log.wait_line(ready, timeout), \
                        f"{service}: no {ready!r}\n" + "\n".join(log.tail())
                finally:
                    log.popen.kill()

    def network(self, key: str) -> str:
        """The docker network of compose.yaml's network ``key`` in this project."""
        out = run_checked(["docker", "network", "ls", "-q", "--filter",
                           f"label=com.docker.compose.project={self.project}", "--filter",
                           f"label=com.docker.compose.network={key}"], timeout=30).split()
        assert len(out) == 1, f"network {key} of {self.project}: {out}"
        return out[0]

    # -- the deployment interface ----------------------------------------------------------
    def start(self, timeout: float = 60.0, collect: bool = True) -> Collector | None:
        """The routers (and the recorder), one collector per site of cell0 (``collect``),
        then the services."""
        self._up(*ROUTERS, ready="listening on", timeout=timeout)
        if self.recorder:  # it must be subscribed before tick 0
            self._up(self.recorder, timeout=timeout)
            router = self.follow("router")
            try:
                assert router.wait_line("joined: system/recorder", timeout), \
                    "\n".join(router.tail())
            finally:
                router.popen.kill()
        if not collect:
            self._up(*self.services, timeout=timeout)
            return None
        self.collector = Collector(self.config)
        for site, (network, router_service, side, _) in SITES.items():
            path = write_config(self.dir / f"{site}-collector.json",
                                client_of(self.config, f"tcp/{router_service}:{PORT}"))
            name = f"{self.project}-collect-{site}"
            self._collector_names.append(name)
            # CollectorProcess runs [*prefix, <this host's python>, -m, ...]: in the container
            # the interpreter is the image's, so the shell drops the host's path.
            prefix = ["docker", "run", "--rm", "--init", "--name", name,
                      "--network", self.network(network),
                      "-v", f"{self.dir}:/collect:ro", "--entrypoint", "sh", self.image,
                      "-c", 'shift; exec python "$@"', "sh"]
            col = CollectorProcess(self.collector, f"/collect/{path.name}", prefix_cmd=prefix,
                                   patterns=[telemetry_pattern(self.config, side)])
            self._collectors.append(col)
            assert col.ready.wait(timeout), f"collector of {site}: {col.errors[-10:]}"
        self._up(*self.services, timeout=timeout)
        return self.collector

    def stop_router(self) -> None:
        """SIGTERM to the central router's container (compose stop): the sites lose each
        other; its restart policy (unless-stopped) leaves it stopped."""
        self.compose("stop", "-t", "10", "router", timeout=60)

    def start_router(self, timeout: float = 30.0) -> None:
        since = time.time() - 1.0
        self.compose("start", "router", timeout=60)
        log = self.follow("router", since)
        try:
            assert log.wait_line("listening on", timeout), "\n".join(log.tail())
        finally:
            log.popen.kill()

    def logs(self, n: int = 20) -> str:
        done = subprocess.run([*self.cmd, "logs", "--no-color", "--tail", str(n)],
                              capture_output=True, text=True, env=self.env, timeout=60)
        return done.stdout[-8000:] + done.stderr[-2000:]

    # -- the end ---------------------------------------------------------------------------
    def wait_services(self, timeout: float) -> dict[str, int]:
        """Until the services (and the recorder) exit by themselves; exit codes."""
        names = [*self.services, *([self.recorder] if self.recorder else [])]
        try:
            out = run_checked(["docker", "wait", *[self.container(n) for n in names]],
                              timeout=timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"not finished in {timeout} s\n{self.logs()}") from None
        return dict(zip(names, map(int, out.split()), strict=True))

    def exit_codes(self) -> dict[str, int | None]:
        """Every container of the project: its exit code, None while running."""
        codes = {}
        for cid in self.compose("ps", "-a", "-q").split():
            state = json.loads(run_checked(["docker", "inspect", "--format",
                                            '{{json .State}}', cid], timeout=30))
            name = json.loads(run_checked(["docker", "inspect", "--format",
                                           '{{json .Config.Labels}}', cid], timeout=30)
                              )["com.docker.compose.service"]
            codes[name] = None if state["Running"] else state["ExitCode"]
        return codes

    def close(self) -> dict[str, int | None]:
        """SIGTERM to the services (if still running), the last telemetry, the collectors,
        then the routers one at a time; every container's exit code."""
        self.compose("stop", "-t", "10", *self.services, timeout=120)
        if self.collector is not None:
            self.collector.drain(timeout=2.0)
        for col in self._collectors:
            col.close()
        # One at a time (docs/deployment.md, a router's close), the site routers first:
        # stopped within a second or two after the central one, they ran past their 1.5 s
        # stop grace (exit 143) in each of 4 tries here; first, they exited 0 (3 of 3).
        for router in ("operator-router", "remote-router", "router"):
            self.compose("stop", "-t", "10", router, timeout=60)
        return self.exit_codes()

    def down(self) -> None:
        for col in self._collectors:
            col.close()
        for name in self._collector_names:
            subprocess.run(["docker", "rm", "-f", name], capture_output=True)
        subprocess.run([*self.cmd, "down", "-v", "--remove-orphans", "-t", "5"],
                       capture_output=True, env=self.env, timeout=120)

