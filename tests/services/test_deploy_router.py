"""``services.router``: the router's config, and real processes that meet only through it.

The echo service is a client in another OS process; this test process is the other client.
Clients never listen, so whatever they exchange goes through the router process.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from services.deployment.launch import router_argv, spawn, write_config
from services.deployment.topology import CLIENT_OVERRIDES, client_of, router_of
from services.router import router_zenoh_config
from services.transport import FifoMailbox, Transport, ZenohConfig
from services.transport.ports import free_port
from tests.support.configs import cell_config

pytestmark = pytest.mark.timeout(120)

ECHO = """
import sys
from services.transport import Transport, ZenohConfig
cfg = ZenohConfig.model_validate_json(sys.argv[1])
with Transport(cfg) as tr:
    pong = tr.publisher(tr.key("slave", "pose"))
    tr.subscribe(tr.key("master", "pose"), pong.put)
    token = tr.declare_presence("slave", "echo")
    print("READY", flush=True)
    sys.stdin.read()
"""


base_config = cell_config


def test_router_config_forces_router_mode_and_drops_a_services_connect():
    cfg = client_of(base_config(), "tcp/10.1.2.3:7447")
    z = router_zenoh_config(cfg)
    assert z.mode == "router" and z.connect == [] and z.effective_listen == [
        "tcp/127.0.0.1:7447"]
    assert z.multicast_scouting is False
    assert z.json5_overrides == cfg.transport.json5_overrides  # overrides pass through


def test_router_config_keeps_a_routers_connect_and_takes_listen():
    cfg = router_of(base_config(), ["tcp/127.0.0.1:7001"], ["tcp/127.0.0.1:7002"])
    z = router_zenoh_config(cfg, listen=["tcp/127.0.0.1:7003"])
    assert z.connect == ["tcp/127.0.0.1:7002"]
    assert z.listen == ["tcp/127.0.0.1:7003"]
    assert "connect/retry" in z.json5_overrides


def test_router_config_with_certificates_is_tls_only_with_access_control(tmp_path):
    security = pytest.importorskip("services.security")
    security.init_certs(tmp_path)
    cfg = router_of(base_config(), ["tls/127.0.0.1:7447"], ["tls/10.0.0.1:7447"])
    z = router_zenoh_config(cfg, certs_dir=tmp_path, cells=["cell0", "cell1"])
    assert z.mode == "router" and z.connect == ["tls/10.0.0.1:7447"]
    ov = z.json5_overrides
    assert ov["transport/link/protocols"] == ["tls"]
    assert ov["transport/link/tls/enable_mtls"] is True
    acl = ov["access_control"]
    assert acl["enabled"] is True and acl["default_permission"] == "deny"
    assert any("cell1" in key for rule in acl["rules"] for key in rule["key_exprs"])
    assert "connect/retry" in ov  # the config's own overrides are kept
    open_cfg = router_zenoh_config(cfg, certs_dir=tmp_path, acl=False)
    assert not any(k.startswith("access_control") for k in open_cfg.json5_overrides)
    with pytest.raises(ValueError, match="tls"):
        router_zenoh_config(router_of(base_config(), ["tcp/127.0.0.1:7447"]),
                            certs_dir=tmp_path)


def _echo_client(cfg, endpoint: str, timeout_ms: int) -> subprocess.Popen:
    z = ZenohConfig.model_validate({
        **cfg.transport.model_dump(), "mode": "client", "listen": None, "connect": [endpoint],
        "json5_overrides": {**CLIENT_OVERRIDES, "connect/timeout_ms": timeout_ms}})
    return subprocess.Popen([sys.executable, "-c", ECHO, z.model_dump_json()],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


def _ping(tr: Transport, pub, box: FifoMailbox, payload: bytes) -> bool:
    """Put until the echo comes back (a just-(re)joined route may miss the first puts)."""
    for _ in range(50):
        pub.put(payload)
        item = box.get(timeout=0.1)
        if item == payload:
            return True
    return False


@pytest.mark.slow
def test_two_clients_reach_each_other_only_through_the_router(tmp_path):
    cfg = base_config()
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    path = write_config(tmp_path / "router.json", router_of(cfg, [endpoint]))
    lonely = _echo_client(cfg, endpoint, timeout_ms=300)
    assert lonely.wait(timeout=30) != 0, "a client cannot start without its router"
    router = spawn("router", router_argv(path, "hub"))
    echo = None
    try:
        assert router.wait_line("listening on", 20), router.tail()
        echo = _echo_client(cfg, endpoint, timeout_ms=10000)
        assert echo.stdout.readline().startswith("READY")
        me = ZenohConfig(mode="client", connect=[endpoint], prefix=cfg.transport.prefix)
        with Transport(me) as tr:
            watcher = tr.watch_presence()
            assert watcher.wait_for(["slave/echo", "system/hub"], timeout=10)
            box = FifoMailbox(100)
            tr.subscribe(tr.key("slave", "pose"), box)
            pub = tr.publisher(tr.key("master", "pose"))
            assert _ping(tr, pub, box, b"one")
            assert router.stop() == 0, "SIGTERM stops the router cleanly"
            assert watcher.wait_gone(["slave/echo", "system/hub"], timeout=10)
            pub.put(b"lost")
            assert box.get(timeout=0.5) is None, "nothing passes without the router"
            router = spawn("router", router_argv(path, "hub"))
            assert router.wait_line("listening on", 20), router.tail()
            assert watcher.wait_for(["slave/echo", "system/hub"], timeout=15)
            assert _ping(tr, pub, box, b"two"), "both clients reconnect to the new router"
    finally:
        if echo is not None:
            echo.stdin.close()
            echo.wait(timeout=10)
        router.stop()


@pytest.mark.slow
def test_router_fails_cleanly_when_its_port_is_taken(tmp_path):
    cfg = base_config()
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    quick = {"listen/timeout_ms": 200}  # zenoh's default keeps trying for about 5 s
    path = write_config(tmp_path / "router.json", router_of(cfg, [endpoint], overrides=quick))
    first = spawn("first", router_argv(path, "first"))
    try:
        assert first.wait_line("listening on", 20)
        second = spawn("second", router_argv(path, "second"))
        assert second.popen.wait(timeout=30) == 1
        assert any("cannot open" in line for line in second.lines)
    finally:
        first.stop()


def test_router_cli_rejects_a_bad_config(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[transport]\nmode = "bridge"\n')
    proc = spawn("bad", router_argv(bad))
    assert proc.popen.wait(timeout=30) == 2
    assert any("transport.mode" in line for line in proc.lines)
