"""compose.yaml for real: the image built, both sites, their routers, the central router and
the recorder in containers on the file's internal networks, the lockstep demo run through
them (docs/deployment.md, "Docker Compose").

* the demo runs to its end: every service exits 0 (the routers on SIGTERM), the records
  equal the one-process reference bit for bit, and the recording lands on the host through
  the recorder's volume, equal to the reference too, and ``teleop report`` reads it;
* stopping the central router's container mid-run sends the slave to HOLD and the master to
  FADE, and both re-engage without a jump when it is started again — the checks of the
  network-namespace test (tests/twosite_checks.py), the same containers throughout.

Compose as a user runs it: ``docker compose`` (v2) where the plugin is there, else Debian's
``docker-compose`` (1.29, this machine), with the project's compose.yaml and deploy/ as they
are, plus an override file of environment variables only (the run's key prefix, the lockstep
settings of the tests, the outage run's scenario). The image's base is $TELEOP_BASE_IMAGE
when set (e.g. python:3.11-slim where a registry is reachable), else the local Debian root of
.ci/base-image (cached). The telemetry reaches the test through one collector container per
site, a client of that site's router (``python -m services.deploy.collect`` in the image).

As root, a Docker engine that does not answer is started for the module and stopped after
it. Skipped, with the reason, without docker, docker-compose, dockerd or debootstrap; under
CI (``CI`` set) that fails instead (tests/conftest.py, ``requires_system``).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
import uuid
from pathlib import Path

import pytest
from twosite_checks import assert_equals_reference, assert_outage, outage
from typer.testing import CliRunner

from dashboards.readback import load_recording
from services.cli import app
from services.config import load_config
from services.deploy.collect import Collector, CollectorProcess, telemetry_pattern
from services.deploy.launch import Proc, spawn, write_config
from services.deploy.topology import LOCKSTEP_OVERRIDES, client_of

ROOT = Path(__file__).resolve().parents[1]
SERVICES = ("master-hw", "master", "slave", "slave-hw")
ROUTERS = ("router", "operator-router", "remote-router")
#: site -> (its network in compose.yaml, its router service, the side it collects, config)
SITES = {"op": ("operator_site", "operator-router", "master", "operator.toml"),
         "rm": ("remote_site", "remote-router", "slave", "remote.toml")}
PORT = 7447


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


def unavailable() -> str | None:
    tools = {"docker": shutil.which("docker"), "docker compose / docker-compose":
             compose_command()}
    if not engine_answers():
        tools["dockerd"] = shutil.which("dockerd") if os.geteuid() == 0 else None
    if not os.environ.get("TELEOP_BASE_IMAGE"):
        tools["debootstrap"] = shutil.which("debootstrap")
    missing = [name for name, found in tools.items() if not found]
    if missing:
        return (f"the compose test needs {', '.join(missing)} (Debian: docker.io, "
                f"docker-compose, debootstrap; dockerd started as root)")
    return None


pytestmark = [pytest.mark.slow, pytest.mark.timeout(900),
              pytest.mark.requires_system(unavailable())]


@pytest.fixture(scope="module")
def engine(tmp_path_factory):
    """A Docker engine that answers: this machine's, or one started here (as root)."""
    if engine_answers():
        yield
        return
    log = tmp_path_factory.mktemp("dockerd") / "dockerd.log"
    with open(log, "w") as out:
        proc = subprocess.Popen(["dockerd", "--exec-opt", "native.cgroupdriver=cgroupfs"],
                                stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    deadline = time.monotonic() + 60
    while not engine_answers():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail(f"dockerd did not start:\n{log.read_text()[-3000:]}", pytrace=False)
        time.sleep(0.2)
    yield
    proc.terminate()
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def _run(cmd: list[str], timeout: float, env: dict | None = None) -> str:
    """Run ``cmd``; its output; AssertionError with the output when it fails."""
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env,
                          cwd=ROOT)
    assert done.returncode == 0, f"{' '.join(cmd)}: exit {done.returncode}\n" \
                                 f"{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done.stdout


def _environment(**extra: str) -> dict[str, str]:
    """This process's environment without TELEOP*/COMPOSE* settings of the user's, plus
    ``extra``: compose.yaml's own defaults then hold."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("TELEOP", "COMPOSE_", "IMPAIR_"))}
    return {**env, **extra}


@pytest.fixture(scope="module")
def image(engine):
    """The project's image, built by compose from compose.yaml's build section, under a tag
    of this run (removed after it; its layers stay cached for the next build)."""
    base = os.environ.get("TELEOP_BASE_IMAGE") or \
        _run(["sh", str(ROOT / ".ci" / "base-image")], timeout=600).split()[-1]
    tag = f"teleop:test-{uuid.uuid4().hex[:10]}"
    env = _environment(TELEOP_IMAGE=tag, TELEOP_BASE_IMAGE=base)
    _run([*compose_command(), "-p", f"teleop-build-{uuid.uuid4().hex[:8]}",
          "--project-directory", str(ROOT), "-f", str(ROOT / "compose.yaml"),
          "--profile", "recorder", "build"], timeout=900, env=env)
    yield tag
    subprocess.run(["docker", "rmi", "--no-prune", tag], capture_output=True)


class ComposeStack:
    """One compose project of compose.yaml (a name of its own), with an override file that
    sets environment variables on every teleop service. The deployment interface of
    tests/twosite_checks.py: :meth:`start`, :meth:`stop_router`, :meth:`start_router`,
    :meth:`logs`; :meth:`close` stops everything, :meth:`down` removes it."""

    def __init__(self, image: str, workdir: Path, environment: dict[str, str], *,
                 recorder: bool = False) -> None:
        self.image, self.dir, self.recorder = image, workdir, recorder
        tag = uuid.uuid4().hex[:10]
        self.project = f"teleop-test-{tag}"
        self.recording_id = f"compose-{tag}"
        self.recordings = workdir / "recordings"
        self.recordings.mkdir()
        # One prefix of this run for every process (the networks are the project's own too).
        environment = {"TELEOP__TRANSPORT__PREFIX": f"test-{tag}", **environment}
        override = workdir / "override.yaml"  # JSON is YAML
        override.write_text(json.dumps({"services": {
            name: {"environment": environment} for name in (*ROUTERS, *SERVICES, "recorder")
        }}, indent=1))
        self.env = _environment(TELEOP_IMAGE=image, TELEOP_RECORDINGS=str(self.recordings),
                                TELEOP_RECORDING_ID=self.recording_id)
        self.cmd = [*compose_command(), "-p", self.project, "--project-directory", str(ROOT),
                    "-f", str(ROOT / "compose.yaml"), "-f", str(override)]
        if recorder:
            self.cmd += ["--profile", "recorder"]
        # What every service of the cell loads (the same prefix, cell and run for all).
        svc_env = {k: v for k, v in environment.items() if k.startswith("TELEOP__")}
        svc_env["TELEOP__RECORDER__RECORDING_ID"] = self.recording_id
        self.config = load_config(ROOT / "deploy" / "operator.toml", environ=svc_env)
        self.collector: Collector | None = None
        self._collectors: list[CollectorProcess] = []
        self._collector_names: list[str] = []

    # -- compose -------------------------------------------------------------------------
    def compose(self, *args: str, timeout: float = 120) -> str:
        return _run([*self.cmd, *args], timeout=timeout, env=self.env)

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
        out = _run(["docker", "network", "ls", "-q", "--filter",
                    f"label=com.docker.compose.project={self.project}", "--filter",
                    f"label=com.docker.compose.network={key}"], timeout=30).split()
        assert len(out) == 1, f"network {key} of {self.project}: {out}"
        return out[0]

    # -- the deployment interface ----------------------------------------------------------
    def start(self, timeout: float = 60.0) -> Collector:
        """The routers (and the recorder), one collector per site, then the four services."""
        self._up(*ROUTERS, ready="listening on", timeout=timeout)
        if self.recorder:  # it must be subscribed before tick 0
            self._up("recorder", timeout=timeout)
            router = self.follow("router")
            try:
                assert router.wait_line("joined: system/recorder", timeout), \
                    "\n".join(router.tail())
            finally:
                router.popen.kill()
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
        self._up(*SERVICES, timeout=timeout)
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
        """Until the four services (and the recorder) exit by themselves; exit codes."""
        names = [*SERVICES, *(["recorder"] if self.recorder else [])]
        try:
            out = _run(["docker", "wait", *[self.container(n) for n in names]], timeout=timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"not finished in {timeout} s\n{self.logs()}") from None
        return dict(zip(names, map(int, out.split()), strict=True))

    def exit_codes(self) -> dict[str, int | None]:
        """Every container of the project: its exit code, None while running."""
        codes = {}
        for cid in self.compose("ps", "-a", "-q").split():
            state = json.loads(_run(["docker", "inspect", "--format",
                                     '{{json .State}}', cid], timeout=30))
            name = json.loads(_run(["docker", "inspect", "--format", '{{json .Config.Labels}}',
                                    cid], timeout=30))["com.docker.compose.service"]
            codes[name] = None if state["Running"] else state["ExitCode"]
        return codes

    def close(self) -> dict[str, int | None]:
        """SIGTERM to the services (if still running), the last telemetry, the collectors,
        then the routers one at a time; every container's exit code."""
        self.compose("stop", "-t", "10", *SERVICES, timeout=120)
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


def lockstep_environment(**fields) -> dict[str, str]:
    """``TELEOP__…`` variables: the tests' lockstep transport settings (every process and
    router, as in tests/test_netns.py) and ``fields`` (``"run.max_ticks": 1500``)."""
    env = {f"TELEOP__TRANSPORT__JSON5_OVERRIDES__{key}": json.dumps(value)
           for key, value in LOCKSTEP_OVERRIDES.items()}
    env.update({"TELEOP__" + key.upper().replace(".", "__"): str(value)
                for key, value in fields.items()})
    return env


@pytest.fixture
def stack_factory(image, tmp_path):
    stacks: list[ComposeStack] = []

    def make(environment: dict[str, str], **kwargs) -> ComposeStack:
        stack = ComposeStack(image, tmp_path, environment, **kwargs)
        stacks.append(stack)
        return stack

    yield make
    for stack in stacks:
        stack.down()


def test_the_demo_runs_through_the_containers_and_equals_the_reference(stack_factory):
    stack = stack_factory(lockstep_environment(), recorder=True)
    cfg = stack.config
    assert cfg.run.scenario == "demo" and cfg.run.max_ticks is None  # the whole demo
    try:
        collector = stack.start()
        finished = stack.wait_services(timeout=420)
    finally:
        codes = stack.close()
    assert finished == dict.fromkeys([*SERVICES, "recorder"], 0), stack.logs()
    assert codes == dict.fromkeys([*ROUTERS, *SERVICES, "recorder"], 0), stack.logs()
    reference = assert_equals_reference(collector, cfg)
    # The recording, on the host through the recorder's volume: the same records.
    path = stack.recordings / "teleop.rrd"
    assert path.is_file(), list(stack.recordings.iterdir())
    recording = load_recording(path)
    assert recording.recording_id == stack.recording_id
    assert recording.records.equal(reference) == []
    assert recording.records.transitions == reference.transitions
    result = CliRunner().invoke(app, ["report", str(path)])
    assert result.exit_code == 0, result.output
    assert "verdict: PASSED" in result.output
    assert (stack.recordings / "report" / "report.html").is_file()


def test_stopping_the_central_router_container_sends_both_sides_safe_and_they_reengage(
        stack_factory):
    stack = stack_factory(lockstep_environment(**{"run.scenario": "free_space",
                                                  "run.max_ticks": 60000}))
    cfg = stack.config
    try:
        ticks = outage(stack, cfg)
    finally:
        codes = stack.close()
    # Stopped cleanly (SIGTERM), the same containers throughout (the router restarted).
    assert codes == dict.fromkeys([*ROUTERS, *SERVICES], 0), stack.logs()
    assert_outage(stack.collector, cfg, ticks)
