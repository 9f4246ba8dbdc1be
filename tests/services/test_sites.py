"""Two sites from one cell file (``teleop up --config cell.toml --site operator|remote``),
as a user runs them in two terminals: real routers, real services, loopback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from services.deployment.sites import site_configs
from services.transport.ports import free_port
from teleop_config.cell import load_config
from tests.support.configs import unique_prefix

pytestmark = pytest.mark.timeout(240)


def _cell_file(tmp_path, **run) -> str:
    op, rm = free_port(), free_port()
    lines = ["[run]", *[f"{k} = {v}" for k, v in {"max_ticks": 600, **run}.items()],
             "[transport]", f'prefix = "{unique_prefix()}"',
             "[sites.operator]", f'router_listen = ["tcp/127.0.0.1:{op}"]',
             "[sites.remote]", f'router_listen = ["tcp/127.0.0.1:{rm}"]',
             f'router_connect = ["tcp/127.0.0.1:{op}"]']
    path = tmp_path / "cell.toml"
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def _up(path: str, site: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "services.cli", "up", "--config", path,
                             "--site", site], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def test_the_site_configs_follow_the_cell_file(tmp_path):
    cfg = load_config(_cell_file(tmp_path), environ={})
    router, services = site_configs(cfg, "remote")
    assert router.transport.mode == "router"
    assert router.transport.listen == cfg.sites.remote.router_listen
    assert router.transport.connect == cfg.sites.operator.router_listen
    assert services.transport.mode == "client"
    assert services.transport.connect == [cfg.sites.remote.client_endpoint]


@pytest.mark.slow
def test_two_sites_from_one_file_run_the_cell_together(tmp_path):
    path = _cell_file(tmp_path)
    operator, remote = _up(path, "operator"), _up(path, "remote")  # two terminals
    outs = {name: proc.communicate(timeout=200)[0]
            for name, proc in (("operator", operator), ("remote", remote))}
    for name, proc in (("operator", operator), ("remote", remote)):
        assert proc.returncode == 0, outs[name][-3000:]
    zero = "{'master': 0, 'master-hw': 0, 'slave': 0, 'slave-hw': 0}"
    for out in outs.values():  # both saw the whole cell's telemetry through their router
        assert f"records complete; lockstep timeouts {zero}" in out, out[-2000:]
    assert "master-hw: exit 0" in outs["operator"] and "slave-hw: exit 0" in outs["remote"]


@pytest.mark.slow
def test_a_site_alone_says_the_cell_is_incomplete_and_fails(tmp_path):
    path = _cell_file(tmp_path, max_ticks=50, startup_timeout_s=1.0, lockstep_timeout_s=0.5)
    alone = _up(path, "operator")
    out = alone.communicate(timeout=200)[0]
    assert alone.returncode == 1, out[-2000:]
    assert "records incomplete" in out
