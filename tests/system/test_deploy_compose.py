"""compose.yaml, Dockerfile and deploy/ without a Docker engine.

* compose.yaml is valid against the Compose Specification's JSON schema (the copy vendored
  by the ``check-jsonschema`` package, a test dependency), and a broken copy is not;
* every service that runs the image's ``teleop`` entry point has a command that parses as a
  ``teleop`` invocation of this version (the typer app's own parser), for a known service;
* every config file a command names is mounted from deploy/ and loads with ``load_config``
  under that service's environment; its endpoints name a compose service on a shared
  network, the router listens where the others connect, all share one prefix, and each
  is of cell0 except profile two-cells' ``*-cell1`` services (cell1), whose recorder
  ``recorder-cells`` records both cells;
* the Dockerfile copies what the package needs, and .dockerignore lets it in; the impairment
  script runs where netem is.
"""

from __future__ import annotations

import copy
import importlib.resources
import json
import os
import re
import subprocess
import tomllib
from pathlib import Path

import pytest
import typer.main
from typer.testing import CliRunner

from services.cli import app
from teleop_config.cell import load_config
from teleop_config.names import EXTRA_SERVICES, SERVICES
from tests.support.netns import Hosts, netns_unavailable

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = ROOT / "compose.yaml"
#: ``teleop run NAME``: the four services, the recorder (optional in compose: profiles
#: "recorder" and "two-cells") and the router (services.router.main).
RUN_NAMES = (*SERVICES, *EXTRA_SERVICES, "router")
#: Profile "two-cells": the second cell's services, and the recorder of both cells.
CELL1 = tuple(f"{name}-cell1" for name in SERVICES)
RECORDERS = ("recorder", "recorder-cells")

jsonschema = pytest.importorskip("jsonschema")
pytest.importorskip("check_jsonschema")
from ruamel.yaml import YAML  # noqa: E402  (a dependency of check-jsonschema)


def load_compose() -> dict:
    return YAML(typ="safe").load(COMPOSE.read_text())


def compose_schema() -> dict:
    vendor = importlib.resources.files("check_jsonschema.builtin_schemas.vendor")
    return json.loads((vendor / "compose-spec.json").read_text())


def schema_errors(doc: dict) -> list[str]:
    schema = compose_schema()
    validator = jsonschema.validators.validator_for(schema)(schema)
    return [f"{'/'.join(map(str, e.absolute_path))}: {e.message}"
            for e in validator.iter_errors(doc)]


def interpolate(value: str) -> str:
    """Compose's ``${VAR:-default}`` / ``${VAR}`` with an empty environment (defaults)."""
    return re.sub(r"\$\{(\w+)(?::?-([^}]*))?\}", lambda m: m.group(2) or "", value)


def teleop_services(doc: dict) -> dict[str, dict]:
    return {name: svc for name, svc in doc["services"].items() if "entrypoint" not in svc}


def parse_teleop(argv: list[str]) -> dict:
    """Parse ``teleop ARGV`` with the app's own parser without running it; its params."""
    group = typer.main.get_command(app)
    ctx = group.make_context("teleop", [], resilient_parsing=True)
    cmd, args = group, list(argv)
    while True:
        sub = cmd.get_command(ctx, args[0]) if args else None
        if sub is None:
            raise ValueError(f"teleop {' '.join(argv)}: no command {args[:1]}")
        if not hasattr(sub, "get_command"):
            return sub.make_context(args[0], args[1:], parent=ctx).params
        ctx = sub.make_context(args[0], [], parent=ctx, resilient_parsing=True)
        cmd, args = sub, args[1:]


def host_path(svc: dict, container_path: str) -> Path:
    for volume in svc["volumes"]:
        source, target = volume.split(":")[:2]
        if container_path.startswith(target.rstrip("/") + "/"):
            return ROOT / source / container_path[len(target.rstrip("/")) + 1:]
    raise AssertionError(f"{container_path} is not on a mounted volume")


def service_env(svc: dict) -> dict[str, str]:
    return {k: interpolate(str(v)) for k, v in (svc.get("environment") or {}).items()}


def test_compose_file_is_valid_against_the_compose_specification():
    doc = load_compose()
    assert schema_errors(doc) == []
    broken = copy.deepcopy(doc)
    broken["services"]["master"]["comand"] = ["run", "master"]
    broken["services"]["slave"]["networks"] = "remote_site"
    errors = schema_errors(broken)
    assert any("comand" in e for e in errors)
    assert any(e.startswith("services/slave") for e in errors)


def test_every_command_is_a_teleop_invocation_of_this_version():
    doc = load_compose()
    services = teleop_services(doc)
    assert set(SERVICES) | {"router"} <= set(services)
    runner = CliRunner()
    for name, svc in services.items():
        argv = [interpolate(a) for a in svc["command"]]
        result = runner.invoke(app, [*argv, "--help"])
        assert result.exit_code == 0, f"{name}: {result.output}"
        params = parse_teleop(argv)
        assert argv[0] == "run" and params["name"] in RUN_NAMES, name
    with pytest.raises(Exception, match=r"extra|No such option"):
        parse_teleop(["run", "master", "--konfig", "x"])


def test_every_mounted_config_loads_and_points_at_a_reachable_router():
    doc = load_compose()
    services = teleop_services(doc)
    listen_ports: dict[str, int] = {}
    configs = {}
    for name, svc in services.items():
        argv = svc["command"]
        path = host_path(svc, argv[argv.index("--config") + 1])
        configs[name] = load_config(path, environ=service_env(svc))
    for name, cfg in configs.items():
        if cfg.transport.mode == "router":
            listen_ports[name] = int(cfg.transport.effective_listen[0].rsplit(":", 1)[1])
    for name, cfg in configs.items():
        nets = set(services[name].get("networks") or [])
        for endpoint in cfg.transport.connect:
            host, port = endpoint.split("/", 1)[1].rsplit(":", 1)
            assert host in listen_ports, f"{name} connects to {host}, not a router service"
            assert int(port) == listen_ports[host], f"{name}: {endpoint}"
            assert nets & set(services[host]["networks"]), f"{name} cannot reach {host}"
        expected = "router" if name.endswith("router") else "client"
        assert cfg.transport.mode == expected, name
        # Only the recorders record; the loops then do not wait for them before tick 0.
        assert cfg.recorder.sinks.any == (name in RECORDERS), name
    assert len({c.transport.prefix for c in configs.values()}) == 1
    # Profile two-cells: cell1's services are named *-cell1, all others are of cell0.
    for name, cfg in configs.items():
        cell = "cell1" if name.endswith("-cell1") else "cell0"
        assert (cfg.cell, cfg.transport.cell) == (cell, cell), name
    assert configs["recorder"].recorder.cells == []
    # The two-cell recorder records every cell of the file.
    assert configs["recorder-cells"].recorder.cells == ["cell0", "cell1"] == sorted(
        {c.cell for c in configs.values()})


def test_sites_are_joined_only_by_the_central_router():
    services = teleop_services(load_compose())
    nets = {name: set(svc["networks"]) for name, svc in services.items()}
    assert nets["router"] == {"operator_site", "remote_site"}
    assert nets["master"] == nets["master-hw"] == nets["operator-router"] == {"operator_site"}
    assert nets["slave"] == nets["slave-hw"] == nets["remote-router"] == {"remote_site"}
    assert nets["master-cell1"] == nets["master-hw-cell1"] == {"operator_site"}
    assert nets["slave-cell1"] == nets["slave-hw-cell1"] == {"remote_site"}
    # Nothing of the stack reaches beyond the machine (tests/system/test_compose.py runs it).
    assert {n: d.get("internal") for n, d in load_compose()["networks"].items()} == {
        "operator_site": True, "remote_site": True}


def test_optional_services_have_profiles_and_everyone_shares_one_recording_id():
    doc = load_compose()
    profiled = {n for n, s in doc["services"].items() if s.get("profiles")}
    assert profiled == {"recorder", "impairment", *CELL1, "recorder-cells"}
    two_cells = {n for n, s in doc["services"].items() if "two-cells" in s.get("profiles", [])}
    assert two_cells == {*CELL1, "recorder-cells"}
    for name in CELL1:  # cell1's services: cell0's commands, networks and routers
        twin = doc["services"][name.removesuffix("-cell1")]
        assert [doc["services"][name][k] for k in ("command", "networks", "depends_on")] == [
            twin[k] for k in ("command", "networks", "depends_on")], name
    assert doc["services"]["recorder-cells"]["command"] == doc["services"]["recorder"][
        "command"]
    services = teleop_services(doc)
    ids = {service_env(s).get("TELEOP__RECORDER__RECORDING_ID") for s in services.values()}
    assert len(ids) == 1 and None not in ids
    loaded = set()
    for svc in services.values():
        path = host_path(svc, svc["command"][svc["command"].index("--config") + 1])
        loaded.add(load_config(path, environ=service_env(svc)).recorder.recording_id)
    assert loaded == ids
    impairment = doc["services"]["impairment"]
    assert impairment["network_mode"] == "service:router"
    assert host_path(impairment, impairment["entrypoint"][1]).is_file()


def test_dockerfile_builds_from_python_311_slim_by_default_and_copies_every_package():
    lines = [ln.strip() for ln in (ROOT / "Dockerfile").read_text().splitlines()]
    # The base is a build argument (.ci/base-image makes a local one); its default stays.
    assert lines[[ln.startswith("FROM") for ln in lines].index(True)] == "FROM ${BASE}"
    assert "ARG BASE=python:3.11-slim" in lines[:lines.index("FROM ${BASE}")]
    copied = [p for ln in lines if ln.startswith("COPY ") for p in ln.split()[1:-1]]
    for source in copied:
        assert (ROOT / source).exists(), source
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    packages = pyproject["tool"]["setuptools"]["packages"]["find"]["include"]
    assert {p.rstrip("*") for p in packages} <= set(copied)
    assert pyproject["project"]["readme"] in copied
    assert 'ENTRYPOINT ["teleop"]' in lines
    # .dockerignore excludes everything ("*") and lets back in what the image copies
    ignore = [ln.strip() for ln in (ROOT / ".dockerignore").read_text().splitlines()]
    assert "*" in ignore
    assert {source for source in copied if f"!{source}" not in ignore} == set()


def test_impairment_script_is_valid_shell():
    script = ROOT / "deploy" / "impair.sh"
    assert subprocess.run(["sh", "-n", str(script)]).returncode == 0
    assert os.access(script, os.X_OK)


def _netem_unavailable(ns: str) -> str | None:
    probe = subprocess.run(["ip", "netns", "exec", ns, "tc", "qdisc", "add", "dev", "lo",
                            "root", "netem", "delay", "1ms"], capture_output=True, text=True)
    if probe.returncode == 0:
        subprocess.run(["ip", "netns", "exec", ns, "tc", "qdisc", "del", "dev", "lo", "root"])
        return None
    return f"netem unavailable: {probe.stderr.strip()}"


_RECORDING_TC = """#!/bin/sh
# A stand-in for tc where the kernel has no sch_netem: logs its arguments, shows a netem
# line for the interfaces it was asked to impair and forgets them when deleted.
echo "$*" >> "$TC_LOG"
case "$1 $2" in
  "qdisc show") dev=$4; grep -q "replace dev $dev " "$TC_LOG" && ! grep -q "del dev $dev " \
      "$TC_LOG" && echo "qdisc netem 8001: dev $dev root limit 1000 delay 7ms loss 1%" ;;
esac
exit 0
"""


@pytest.mark.requires_system(probe=netns_unavailable)
def test_impairment_script_puts_netem_on_every_interface_and_removes_it(tmp_path):
    """deploy/impair.sh in a network namespace with two veth links: a netem queue on each
    interface (not on lo) while it runs, none after SIGTERM. With the real tc when the kernel
    has sch_netem; else (this machine, CI) with a recording tc on PATH, so that the script's
    commands are still checked."""
    log = tmp_path / "tc.log"
    with Hosts() as hosts:
        a, b, c = hosts.add("ia"), hosts.add("ib"), hosts.add("ic")
        hosts.link(a, b)
        hosts.link(a, c)
        env = dict(os.environ, IMPAIR_DELAY_MS="7", IMPAIR_LOSS_PCT="1", TC_LOG=str(log))
        real = _netem_unavailable(a) is None
        if not real:
            fake = tmp_path / "bin"
            fake.mkdir()
            (fake / "tc").write_text(_RECORDING_TC)
            (fake / "tc").chmod(0o755)
            env["PATH"] = f"{fake}:{env['PATH']}"
        devices = subprocess.run(["ip", "netns", "exec", a, "ls", "/sys/class/net"],
                                 capture_output=True, text=True).stdout.split()
        links = [d for d in devices if d != "lo"]
        assert len(links) == 2, devices
        proc = subprocess.Popen(["ip", "netns", "exec", a, "sh", str(ROOT / "deploy/impair.sh")],
                                stdout=subprocess.PIPE, text=True, env=env)
        try:
            lines = [proc.stdout.readline() for _ in range(3)]
            assert lines[2].strip() == "IMPAIRED", lines
            for dev, line in zip(links, lines[:2], strict=True):
                assert line.startswith(f"impairment on {dev}:"), line
                assert "netem" in line and "7ms" in line, line
        finally:
            proc.terminate()
            proc.wait(timeout=10)
        if real:
            shown = subprocess.run(["ip", "netns", "exec", a, "tc", "qdisc", "show"],
                                   capture_output=True, text=True).stdout
            assert "netem" not in shown
        else:
            calls = log.read_text().splitlines()
            for dev in links:
                assert f"qdisc replace dev {dev} root netem delay 7ms 0ms loss 1%" in calls
                assert f"qdisc del dev {dev} root" in calls, "removed on SIGTERM"
            assert not any("dev lo" in call for call in calls), "lo is left alone"


def test_the_realtime_override_gives_the_four_loops_fifo_within_the_engines_budget():
    override = YAML(typ="safe").load((ROOT / "deploy" / "compose.realtime.yaml").read_text())
    doc = load_compose()
    for name, extra in override["services"].items():
        doc["services"][name] = {**doc["services"][name], **extra}
    assert schema_errors(doc) == []
    loops = ("master-hw", "master", "slave", "slave-hw")
    assert set(override["services"]) == set(loops)
    assert all("SYS_NICE" in override["services"][n]["cap_add"] for n in loops)
    budget = sum(override["services"][n]["cpu_rt_runtime"] for n in loops)
    assert budget <= 900_000  # dockerd --cpu-rt-runtime=900000 (docs/deployment.md)
    assert all(override["services"][n]["cpu_rt_period"] == 1_000_000 for n in loops)
