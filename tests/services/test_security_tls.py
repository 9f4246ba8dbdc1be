"""services.security.tls: the zenoh 1.10 keys it sets, argument checks, and what Zenoh does with
them in this process (a TLS-only router refuses a TCP listener; hostname verification)."""

from __future__ import annotations

import json
import stat
from pathlib import Path

import pytest
import zenoh

from services.security import (
    default_policy,
    init_certs,
    router_config,
    secure_client_config,
    tls_endpoint,
    tls_identity_overrides,
    tls_overrides,
    usrpwd_overrides,
    write_dictionary,
)
from services.security.certs import issue_identity
from services.transport import Transport, ZenohConfig, to_zenoh_config
from tests.support.configs import unique_prefix
from tests.support.transport_fixtures import free_port

pytestmark = pytest.mark.timeout(120)

TLS = "transport/link/tls/"


@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory):
    return init_certs(tmp_path_factory.mktemp("certs"), ["master", "router"])


def _get(conf: zenoh.Config, key: str):
    return json.loads(conf.get_json(key))


def test_identity_overrides_set_the_verified_keys(certs) -> None:
    conf = to_zenoh_config(
        ZenohConfig(mode="router", json5_overrides=tls_identity_overrides(
            certs.directory, "router", listen=True
        ))
    )  # fmt: skip
    assert _get(conf, TLS + "root_ca_certificate") == str(certs.ca_cert.resolve())
    for side in ("listen", "connect"):
        assert _get(conf, TLS + f"{side}_certificate") == str(certs["router"].cert.resolve())
        assert _get(conf, TLS + f"{side}_private_key") == str(certs["router"].key.resolve())
    assert _get(conf, TLS + "enable_mtls") is True
    assert _get(conf, TLS + "verify_name_on_connect") is True
    assert _get(conf, "transport/link/protocols") == ["tls"]


def test_connector_without_certificate_and_options(certs) -> None:
    out = tls_overrides(certs.ca_cert, mtls=False, verify_name=False, tls_only=False)
    assert TLS + "connect_certificate" not in out and TLS + "listen_certificate" not in out
    assert out[TLS + "enable_mtls"] is False and "transport/link/protocols" not in out


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"cert": "CERT"}, "cert, key"),
        ({"listen": True}, "cert"),
        ({"ca": "/nonexistent/ca.pem"}, "ca: no such file"),
        ({"cert": "/nonexistent/c.pem", "key": "KEY"}, "cert: no such file"),
    ],
)
def test_tls_overrides_argument_errors(certs, kwargs: dict, match: str) -> None:
    real = {"CERT": certs["master"].cert, "KEY": certs["master"].key}
    args = {k: real.get(v, v) if isinstance(v, str) else v for k, v in kwargs.items()}
    with pytest.raises(ValueError, match=match):
        tls_overrides(args.pop("ca", certs.ca_cert), **args)


def test_tls_endpoint() -> None:
    assert tls_endpoint("127.0.0.1", 7447) == "tls/127.0.0.1:7447"
    assert tls_endpoint("::1", 7447) == "tls/[::1]:7447"
    with pytest.raises(ValueError, match="port"):
        tls_endpoint("host", 70000)


def test_secure_client_config_never_listens(certs) -> None:
    cfg = secure_client_config(certs.directory, "master", ["tls/127.0.0.1:7447"], prefix="p")
    assert cfg.mode == "client" and cfg.effective_listen == [] and not cfg.multicast_scouting
    peer = secure_client_config(certs.directory, "master", ["tls/127.0.0.1:7447"], mode="peer")
    assert peer.effective_listen == []
    assert peer.json5_overrides["transport/link/protocols"] == ["tls"]


def test_router_config_is_tls_only_with_access_control(certs) -> None:
    cfg = router_config(certs.directory, ["tls/127.0.0.1:7447"], policy=default_policy())
    conf = to_zenoh_config(cfg)
    assert _get(conf, "listen/endpoints") == ["tls/127.0.0.1:7447"]
    assert _get(conf, "transport/link/protocols") == ["tls"]
    assert _get(conf, "access_control/enabled") is True
    with pytest.raises(ValueError, match="not a tls/ endpoint"):
        router_config(certs.directory, ["tcp/127.0.0.1:7447"], policy=None)


def test_tls_only_router_cannot_open_a_plain_tcp_listener(certs) -> None:
    """Even if someone adds a tcp/ listener by hand, Zenoh refuses to open it."""
    overrides = tls_identity_overrides(certs.directory, "router", listen=True)
    cfg = ZenohConfig(
        mode="router", listen=[f"tcp/127.0.0.1:{free_port()}"], json5_overrides=overrides
    )
    with pytest.raises(zenoh.ZError, match="Unsupported protocol: tcp"):
        Transport(cfg).open()


@pytest.mark.parametrize("verify", [True, False])
def test_verify_name_on_connect_checks_the_router_san(certs, verify: bool) -> None:
    """A router certificate valid only for router.example.org, reached at 127.0.0.1."""
    from cryptography.hazmat.primitives import serialization
    from cryptography.x509 import load_pem_x509_certificate

    base = certs.directory
    ca_key = serialization.load_pem_private_key((base / "ca.key").read_bytes(), None)
    ca_cert = load_pem_x509_certificate((base / "ca.pem").read_bytes())
    issue_identity(base, "far", ca_key, ca_cert, hosts=["router.example.org"], loopback=False)
    prefix, endpoint = unique_prefix(), tls_endpoint("127.0.0.1", free_port())
    with Transport(router_config(base, [endpoint], policy=None, identity="far", prefix=prefix)):
        overrides = tls_identity_overrides(base, "master")
        overrides[TLS + "verify_name_on_connect"] = verify
        client = Transport(
            ZenohConfig(mode="client", connect=[endpoint], prefix=prefix, json5_overrides=overrides)
        )
        if verify:
            with pytest.raises(zenoh.ZError, match="Unable to connect"):
                client.open()
        else:
            with client:
                assert client.session.info.routers_zid()


# --------------------------------------------------------------------------- user/password


def test_usrpwd_overrides() -> None:
    assert usrpwd_overrides("master", "pw") == {
        "transport/auth/usrpwd/user": "master",
        "transport/auth/usrpwd/password": "pw",
    }
    with pytest.raises(ValueError, match="user, password"):
        usrpwd_overrides("master")
    with pytest.raises(ValueError, match="dictionary_file"):
        usrpwd_overrides()
    with pytest.raises(ValueError, match="dictionary_file: no such file"):
        usrpwd_overrides(dictionary_file="/nonexistent/users.txt")


def test_write_dictionary_format_and_mode(tmp_path: Path) -> None:
    path = write_dictionary(tmp_path / "users.txt", {"master": "a b:c", "slave": "x"})
    assert path.read_text() == "master:a b:c\nslave:x\n"
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    conf = to_zenoh_config(ZenohConfig(mode="router", json5_overrides=usrpwd_overrides(
        dictionary_file=path
    )))  # fmt: skip
    assert _get(conf, "transport/auth/usrpwd/dictionary_file") == str(path.resolve())
    for bad in ({"a:b": "pw"}, {"": "pw"}, {"u": ""}, {"u": "p\nq"}):
        with pytest.raises(ValueError, match="credentials"):
            write_dictionary(tmp_path / "bad.txt", bad)


@pytest.mark.slow
def test_bench_smoke() -> None:
    from services.bench.security import MODES, run

    results = run(opens=2, pings=20)
    assert set(results) == set(MODES)
    for item in results.values():
        assert item["open"]["p50_ms"] > 0 and item["rtt"]["p50_ms"] > 0
