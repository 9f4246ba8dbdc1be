"""Zenoh settings for TLS links with mutual authentication, and user/password authentication.

Everything here returns plain ``{"zenoh/config/path": value}`` dicts for
``ZenohConfig.json5_overrides`` (or whole :class:`ZenohConfig` objects), using the zenoh 1.10
keys checked by running (docs/security.md):

* ``transport/link/tls/root_ca_certificate``: CA that verifies the other side (both sides);
* ``transport/link/tls/listen_certificate`` / ``listen_private_key``: what a listener shows;
* ``transport/link/tls/connect_certificate`` / ``connect_private_key``: what a connector shows;
* ``transport/link/tls/enable_mtls``: ``true`` on the listener *requires* a client
  certificate signed by the CA; ``true`` on the connector makes it *present* its certificate
  (without it, a client holding a certificate still connects anonymously and is refused);
* ``transport/link/tls/verify_name_on_connect``: the connector checks the listener's
  certificate against the endpoint's host (the SAN ``127.0.0.1`` / ``localhost`` on loopback);
* ``transport/link/protocols: ["tls"]``: the session refuses to open or accept any other link
  (opening with a ``tcp/`` listener fails: "Unsupported protocol: tcp");
* ``transport/auth/usrpwd/{user,password,dictionary_file}``: user/password authentication.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

from services.security.acl import access_control_overrides
from services.security.certs import identity_paths
from services.security.policy import AccessPolicy
from teleop_config.transport import ZenohConfig, validate_endpoint

__all__ = [
    "router_config",
    "secure_client_config",
    "tls_endpoint",
    "tls_identity_overrides",
    "tls_overrides",
    "usrpwd_overrides",
    "write_dictionary",
]

TLS = "transport/link/tls/"
USRPWD = "transport/auth/usrpwd/"


def tls_endpoint(host: str = "127.0.0.1", port: int = 7447) -> str:
    """``tls/<host>:<port>`` (IPv6 hosts are bracketed)."""
    if ":" in host and not host.startswith("["):
        host = f"[{host}]"
    return validate_endpoint(f"tls/{host}:{int(port)}")


def _path(name: str, value: str | os.PathLike[str] | None) -> str | None:
    if value is None:
        return None
    path = Path(value)
    if not path.is_file():
        raise ValueError(f"{name}: no such file {str(path)!r}")
    return str(path.resolve())


def tls_overrides(
    ca: str | os.PathLike[str],
    cert: str | os.PathLike[str] | None = None,
    key: str | os.PathLike[str] | None = None,
    *,
    listen: bool = False,
    mtls: bool = True,
    verify_name: bool = True,
    tls_only: bool = True,
) -> dict[str, Any]:
    """TLS overrides: trust ``ca``; show ``cert``/``key`` when connecting (and listening).

    With ``mtls`` a listener demands a CA-signed client certificate and a connector presents
    its own. ``cert``/``key`` may be omitted for a connector that has none (it is refused by a
    listener with mTLS). ``tls_only`` whitelists the ``tls`` protocol alone.
    """
    if (cert is None) != (key is None):
        raise ValueError("cert, key: give both or neither")
    if listen and cert is None:
        raise ValueError("cert: a TLS listener needs a certificate and a key")
    out: dict[str, Any] = {TLS + "root_ca_certificate": _path("ca", ca)}
    cert_path, key_path = _path("cert", cert), _path("key", key)
    if cert_path is not None:
        out[TLS + "connect_certificate"] = cert_path
        out[TLS + "connect_private_key"] = key_path
        if listen:
            out[TLS + "listen_certificate"] = cert_path
            out[TLS + "listen_private_key"] = key_path
    out[TLS + "enable_mtls"] = bool(mtls)
    out[TLS + "verify_name_on_connect"] = bool(verify_name)
    if tls_only:
        out["transport/link/protocols"] = ["tls"]
    return out


def tls_identity_overrides(
    certs_dir: str | os.PathLike[str], identity: str, *, listen: bool = False, mtls: bool = True
) -> dict[str, Any]:
    """:func:`tls_overrides` for ``identity`` in a ``teleop certs init`` directory."""
    paths = identity_paths(certs_dir, identity)
    return tls_overrides(
        Path(certs_dir) / "ca.pem", paths.cert, paths.key, listen=listen, mtls=mtls
    )


def usrpwd_overrides(
    user: str | None = None,
    password: str | None = None,
    dictionary_file: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """User/password authentication: a connector gives ``user`` and ``password``; a listener
    checks them against ``dictionary_file`` (``user:password`` lines, :func:`write_dictionary`).
    A listener with a dictionary refused connectors with a wrong password, an unknown user,
    or no credentials at all (zenoh 1.10)."""
    if (user is None) != (password is None):
        raise ValueError("user, password: give both or neither")
    if user is None and dictionary_file is None:
        raise ValueError("give user and password, a dictionary_file, or both")
    out: dict[str, Any] = {}
    if user is not None:
        out[USRPWD + "user"] = user
        out[USRPWD + "password"] = password
    if dictionary_file is not None:
        out[USRPWD + "dictionary_file"] = _path("dictionary_file", dictionary_file)
    return out


def write_dictionary(path: str | os.PathLike[str], credentials: Mapping[str, str]) -> Path:
    """Write a Zenoh user/password dictionary (``user:password`` per line, mode 0600)."""
    lines = []
    for user, password in credentials.items():
        if not user or ":" in user or any(c in user + password for c in "\r\n"):
            raise ValueError(f"credentials: user {user!r} must be non-empty, without ':'/newline")
        if not password:
            raise ValueError(f"credentials: empty password for {user!r}")
        lines.append(f"{user}:{password}\n")
    target = Path(path)
    fd = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as handle:
        handle.writelines(lines)
    os.chmod(target, 0o600)
    return target


def secure_client_config(
    certs_dir: str | os.PathLike[str],
    identity: str,
    connect: Sequence[str],
    *,
    mode: Literal["client", "peer"] = "client",
    prefix: str = "teleop",
    cell: str = "cell0",
    extra: Mapping[str, Any] | None = None,
) -> ZenohConfig:
    """A service's config: ``identity``'s certificate, mTLS, TLS only, no multicast.

    ``mode="client"`` (the default, and the secure choice): the service does not listen,
    so nothing can reach it except through the router and its access control. A ``peer``
    gets no listener either (``listen=[]``) for the same reason.
    """
    overrides = {**tls_identity_overrides(certs_dir, identity), **(extra or {})}
    return ZenohConfig(
        mode=mode,
        listen=None if mode == "client" else [],
        connect=list(connect),
        multicast_scouting=False,
        prefix=prefix,
        cell=cell,
        json5_overrides=overrides,
    )


def router_config(
    certs_dir: str | os.PathLike[str],
    listen: Sequence[str],
    *,
    policy: AccessPolicy | None,
    identity: str = "router",
    prefix: str = "teleop",
    cells: Sequence[str] = ("cell0",),
    extra: Mapping[str, Any] | None = None,
) -> ZenohConfig:
    """The router: TLS listeners only, mTLS required, access control from ``policy``.

    ``policy=None`` disables access control (any CA-signed identity may do anything); pass
    ``defaults.default_policy()`` for the cell policy.
    """
    for endpoint in listen:
        if not endpoint.startswith("tls/"):
            raise ValueError(f"listen: {endpoint!r} is not a tls/ endpoint")
    overrides = tls_identity_overrides(certs_dir, identity, listen=True)
    if policy is not None:
        overrides.update(access_control_overrides(policy, prefix=prefix, cells=cells))
    overrides.update(extra or {})
    return ZenohConfig(
        mode="router",
        listen=list(listen),
        multicast_scouting=False,
        prefix=prefix,
        cell=cells[0],
        json5_overrides=overrides,
    )
