"""compose.yaml for real: the image built, both sites, their routers, the central router and
the recorder in containers on the file's internal networks, the lockstep demo run through
them (docs/deployment.md, "Docker Compose").

* the demo runs to its end: every service exits 0 (the routers on SIGTERM), the records
  equal the one-process reference bit for bit, and the recording lands on the host through
  the recorder's volume, equal to the reference too, and ``teleop report`` reads it;
* stopping the central router's container mid-run sends the slave to HOLD and the master to
  FADE, and both re-engage without a jump when it is started again — the checks of the
  network-namespace test (tests/support/twosite_checks.py), the same containers throughout;
* profile two-cells (a short run): cell0's and cell1's services and the recorder of both
  exit 0, and each cell's recording lands on the host in its own folder with its own id,
  equal to the reference (tests/support/compose_stack.py drives the file).

Compose as a user runs it: ``docker compose`` (v2) where the plugin is there, else Debian's
``docker-compose`` (1.29, this machine), with the project's compose.yaml and deploy/ as they
are, plus an override file of environment variables only (the run's key prefix, the lockstep
settings of the tests, the outage run's motion). The image's base is $TELEOP_BASE_IMAGE
when set (e.g. python:3.11-slim where a registry is reachable), else the local Debian root of
.ci/base-image (cached). The telemetry reaches the test through one collector container per
site, a client of that site's router (``python -m services.deployment.collect`` in the image).

As root, a Docker engine that does not answer is started for the module and stopped after
it. Skipped, with the reason, without docker, docker-compose, dockerd or debootstrap; under
CI (``CI`` set) that fails instead (tests/conftest.py, ``requires_system``).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import threading
import uuid

import pytest
from typer.testing import CliRunner

from dashboards.readback import load_recording
from services.cli import app
from services.deployment.topology import LOCKSTEP_OVERRIDES
from services.local import run_reference
from tests.support.compose_stack import (
    CELLS_RECORDER,
    ROOT,
    ROUTERS,
    SERVICES,
    ComposeStack,
    clean_environment,
    compose_command,
    engine_answers,
    run_checked,
)
from tests.support.twosite_checks import assert_equals_reference, assert_outage, outage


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
              pytest.mark.requires_system(probe=unavailable)]


@pytest.fixture(scope="module")
def engine(tmp_path_factory):
    """A Docker engine that answers: this machine's, or one started here (as root)."""
    if engine_answers():
        yield
        return
    log = tmp_path_factory.mktemp("dockerd") / "dockerd.log"
    proc = subprocess.Popen(["dockerd", "--exec-opt", "native.cgroupdriver=cgroupfs"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    listening = threading.Event()

    def copy_log() -> None:  # dockerd's output to the log; its API line is the event
        with open(log, "w") as out:
            for line in proc.stdout:
                out.write(line)
                out.flush()
                if "API listen on" in line:
                    listening.set()
        listening.set()  # it exited

    threading.Thread(target=copy_log, daemon=True).start()
    if not listening.wait(60) or proc.poll() is not None or not engine_answers():
        proc.kill()
        pytest.fail(f"dockerd did not start:\n{log.read_text()[-3000:]}", pytrace=False)
    yield
    proc.terminate()
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


@pytest.fixture(scope="module")
def image(engine):
    """The project's image, built by compose from compose.yaml's build section, under a tag
    of this run (removed after it; its layers stay cached for the next build)."""
    base = os.environ.get("TELEOP_BASE_IMAGE") or \
        run_checked(["sh", str(ROOT / ".ci" / "base-image")], timeout=600).split()[-1]
    tag = f"teleop:test-{uuid.uuid4().hex[:10]}"
    env = clean_environment(TELEOP_IMAGE=tag, TELEOP_BASE_IMAGE=base)
    run_checked([*compose_command(), "-p", f"teleop-build-{uuid.uuid4().hex[:8]}",
                 "--project-directory", str(ROOT), "-f", str(ROOT / "compose.yaml"),
                 "--profile", "recorder", "build"], timeout=900, env=env)
    yield tag
    subprocess.run(["docker", "rmi", "--no-prune", tag], capture_output=True)


def lockstep_environment(**fields) -> dict[str, str]:
    """``TELEOP__…`` variables: the tests' lockstep transport settings (every process and
    router, as in tests/system/test_netns.py) and ``fields`` (``"run.max_ticks": 1500``)."""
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
    assert cfg.run.motion == "demo" and cfg.run.max_ticks is None  # the whole demo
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
    stack = stack_factory(lockstep_environment(**{"run.motion": "free_space",
                                                  "run.max_ticks": 60000}))
    cfg = stack.config
    try:
        ticks = outage(stack, cfg)
    finally:
        codes = stack.close()
    # Stopped cleanly (SIGTERM), the same containers throughout (the router restarted).
    assert codes == dict.fromkeys([*ROUTERS, *SERVICES], 0), stack.logs()
    assert_outage(stack.collector, cfg, ticks)


#: A short run for the two cells (CI's compose budget): the demo's free-space phase.
TWO_CELL_TICKS = 1500


def test_two_cells_and_one_recorder_of_both_through_the_containers(stack_factory):
    """Profile two-cells: cell1's services beside cell0's through the same routers, and
    recorder-cells writing each cell into its own file on the host, with its own id."""
    stack = stack_factory(lockstep_environment(**{"run.max_ticks": TWO_CELL_TICKS}),
                          two_cells=True)
    try:
        stack.start(collect=False)
        finished = stack.wait_services(timeout=300)
    finally:
        codes = stack.close()
    names = [*stack.services, CELLS_RECORDER]
    assert finished == dict.fromkeys(names, 0), stack.logs()
    assert codes == dict.fromkeys([*ROUTERS, *names], 0), stack.logs()
    reference = run_reference(stack.config).records
    assert sorted(p.name for p in stack.recordings.iterdir()) == ["cell0", "cell1"]
    for cell in ("cell0", "cell1"):
        recording = load_recording(stack.recordings / cell / "teleop.rrd")
        assert recording.recording_id == f"{stack.recording_id}-{cell}"
        assert recording.config().cell == cell
        assert recording.records.equal(reference) == [], cell
        assert recording.records.transitions == reference.transitions, cell
    result = CliRunner().invoke(app, ["report", str(stack.recordings / "cell1")])
    assert result.exit_code == 0 and "verdict:" in result.output, result.output
    assert (stack.recordings / "cell1" / "report" / "report.html").is_file()
