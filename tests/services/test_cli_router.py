"""``teleop run router`` takes the router's options itself (docs/deployment.md shows
``teleop run router --config FILE --certs DIR``): a TLS router from the CLI, and the other
services refuse them."""

from __future__ import annotations

import signal
import sys

import pytest
from typer.testing import CliRunner

from services.cli import app
from services.deployment.launch import spawn, write_config
from services.security import init_certs
from services.transport.ports import free_port
from teleop_config.cell import load_config
from tests.support.configs import unique_prefix

pytestmark = pytest.mark.timeout(120)


@pytest.mark.slow
def test_teleop_run_router_with_certs_listens_on_tls_and_stops_on_sigterm(tmp_path):
    init_certs(tmp_path / "certs")
    cfg = load_config(overrides={"transport.prefix": unique_prefix(),
                                 "transport.mode": "router"}, environ={})
    path = write_config(tmp_path / "router.json", cfg)
    endpoint = f"tls/127.0.0.1:{free_port()}"
    router = spawn("rt", [sys.executable, "-m", "services.cli", "run", "router", "--config",
                          str(path), "--certs", str(tmp_path / "certs"), "--name", "central",
                          "--listen", endpoint, "--cell", "cell0", "--cell", "cell1"])
    try:
        assert router.wait_line(f"listening on ['{endpoint}']", 60), router.tail()
        assert any("router central" in line for line in router.lines), router.tail()
        router.popen.send_signal(signal.SIGTERM)
        assert router.popen.wait(10) == 0, router.tail()
    finally:
        router.stop(1)


@pytest.mark.parametrize("args", [["master", "--certs", "x"], ["slave", "--no-acl"],
                                  ["recorder", "--listen", "tcp/127.0.0.1:7447"]])
def test_the_router_options_are_refused_for_a_service(args):
    result = CliRunner().invoke(app, ["run", *args])
    assert result.exit_code == 2 and "only for 'teleop run router'" in result.output


def test_a_certs_path_that_is_no_directory_is_refused(tmp_path):
    result = CliRunner().invoke(app, ["run", "router", "--certs", str(tmp_path / "none")])
    assert result.exit_code == 2 and "--certs" in result.output
