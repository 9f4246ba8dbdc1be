"""`ZenohConfig`: the topology part of every service's configuration, and its `zenoh.Config`.

Defaults are safe for one machine: peer mode, listening on an ephemeral loopback port only,
multicast scouting off (nothing is discovered or exposed unless asked for). To join two
machines or a router, set ``connect`` (and ``listen`` on the side that accepts); see
docs/transport.md.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, Literal

import zenoh
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from teleop_config.names import validate_chunks

__all__ = ["ENDPOINT_PROTOCOLS", "SINGLE_WORKER_RUNTIME", "ZenohConfig", "apply_runtime",
           "to_zenoh_config", "validate_endpoint"]

#: ``ZENOH_RUNTIME`` for ``runtime="single_worker"``: every internal pool of Zenoh (tx, rx,
#: acceptor, net) handed over to one app runtime with one worker thread: a sample no longer
#: hops between tx, rx and acceptor threads, which costs less CPU and time per message
#: (docs/performance.md, "Realtime settings"; ``python -m services.bench.zenoh_raw
#: --runtime``).
SINGLE_WORKER_RUNTIME = ("(app: (worker_threads: 1), tx: (handover: app), rx: (handover: app),"
                         " acc: (handover: app), net: (handover: app))")

#: Protocols whose address is ``host:port`` (host may be a name, IPv4 or ``[IPv6]``).
_HOSTPORT_PROTOCOLS = ("tcp", "udp", "tls", "quic", "ws")
#: Protocols whose address is a path.
_PATH_PROTOCOLS = ("unixsock-stream", "unixpipe")
ENDPOINT_PROTOCOLS = _HOSTPORT_PROTOCOLS + _PATH_PROTOCOLS

_HOSTPORT = re.compile(r"^(?P<host>\[[0-9a-fA-F:.%\w]+\]|[A-Za-z0-9._-]+):(?P<port>\d{1,5})$")

#: Listen endpoints used when ``listen`` is left unset, per mode.
DEFAULT_LISTEN: dict[str, list[str]] = {
    "peer": ["tcp/127.0.0.1:0"],
    "router": ["tcp/127.0.0.1:7447"],
    "client": [],
}


def validate_endpoint(endpoint: str) -> str:
    """Return ``endpoint`` if it reads ``<proto>/<address>[?metadata][#config]``.

    Raises ``ValueError`` saying what is wrong (the pydantic field name is added by the caller).
    """
    if not isinstance(endpoint, str) or "/" not in endpoint:
        raise ValueError(f"endpoint {endpoint!r} is not '<proto>/<address>', e.g. tcp/host:7447")
    proto, address = endpoint.split("/", 1)
    address = re.split(r"[?#]", address, maxsplit=1)[0]
    if proto in _PATH_PROTOCOLS:
        if not address:
            raise ValueError(f"endpoint {endpoint!r}: empty path")
        return endpoint
    if proto not in _HOSTPORT_PROTOCOLS:
        raise ValueError(
            f"endpoint {endpoint!r}: unknown protocol {proto!r}, expected one of "
            f"{', '.join(ENDPOINT_PROTOCOLS)}"
        )
    match = _HOSTPORT.match(address)
    if match is None:
        raise ValueError(f"endpoint {endpoint!r}: address is not host:port")
    if int(match["port"]) > 65535:
        raise ValueError(f"endpoint {endpoint!r}: port out of range")
    return endpoint


def _insert(conf: zenoh.Config, key: str, value: Any) -> None:
    try:
        text = json.dumps(value)
    except TypeError as exc:
        raise ValueError(f"json5_overrides[{key!r}]: value is not JSON ({exc})") from None
    try:
        conf.insert_json5(key, text)
    except zenoh.ZError as exc:
        raise ValueError(f"json5_overrides[{key!r}]: zenoh rejected {value!r}: {exc}") from None


class ZenohConfig(BaseModel):
    """How a service joins the Zenoh network, and where its keys live.

    ``listen=None`` means the per-mode default (:data:`DEFAULT_LISTEN`): an ephemeral loopback
    port for a peer (other peers reach it through gossip), 127.0.0.1:7447 for a router.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    mode: Literal["peer", "client", "router"] = "peer"
    listen: list[str] | None = None
    connect: list[str] = Field(default_factory=list)
    multicast_scouting: bool = False
    gossip_scouting: bool = True
    #: Zenoh's shared-memory transport (on by default in zenoh 1.x: payloads from 3 kB, i.e.
    #: telemetry batches, go through 16 MB pools in /dev/shm to every local session). Off:
    #: the control messages are ~100-300 B; with it on, sessions run the pools' watchdog
    #: threads, and the test suite left ~30 pool files (16 MB each) in /dev/shm.
    shared_memory: bool = False
    #: How a site's hardware and controller exchange ``hw/joint_state`` and
    #: ``hw/torque_cmd``: ``"unix"``, datagrams between the two loop threads on one machine
    #: (services/transport/site_link.py; 0.3 core less for a realtime cell on the reference
    #: machine, and each lockstep tick two network hops shorter), or ``"zenoh"``, where the
    #: two run on different machines. In lockstep the hardware's joint states also go out
    #: on Zenoh: the other site's hardware paces itself on them.
    site_link: Literal["unix", "zenoh"] = "unix"
    #: Where the ``"unix"`` site links' sockets go (private to the user); default
    #: ``$TMPDIR/teleop-<uid>``.
    site_link_dir: str | None = None
    prefix: str = "teleop"
    cell: str = "cell0"
    runtime: Literal["single_worker", "zenoh_default"] = "single_worker"
    json5_overrides: dict[str, Any] = Field(default_factory=dict)

    @field_validator("listen", "connect")
    @classmethod
    def _endpoints(cls, value: list[str] | None) -> list[str] | None:
        for endpoint in value or []:
            validate_endpoint(endpoint)
        return value

    @field_validator("prefix")
    @classmethod
    def _prefix(cls, value: str) -> str:
        return validate_chunks("prefix", value)

    @field_validator("cell")
    @classmethod
    def _cell(cls, value: str) -> str:
        return validate_chunks("cell", value, single=True)

    @field_validator("json5_overrides")
    @classmethod
    def _overrides(cls, value: dict[str, Any]) -> dict[str, Any]:
        probe = zenoh.Config()  # zenoh itself checks the keys and the value types
        for key, item in value.items():
            if not key or key.startswith("/") or key.endswith("/"):
                raise ValueError(f"override key {key!r} must be a path like 'transport/link/tx'")
            _insert(probe, key, item)
        return value

    @model_validator(mode="after")
    def _client_does_not_listen(self) -> ZenohConfig:
        if self.mode == "client" and self.listen:
            raise ValueError("listen: a client does not listen; use mode='peer' or 'router'")
        if self.mode == "client" and not self.connect and not self.multicast_scouting:
            raise ValueError("connect: a client needs a router to connect to (or scouting)")
        return self

    @property
    def effective_listen(self) -> list[str]:
        """The listen endpoints that will be configured."""
        return list(DEFAULT_LISTEN[self.mode] if self.listen is None else self.listen)


@contextmanager
def apply_runtime(cfg: ZenohConfig) -> Iterator[None]:
    """Choose Zenoh's thread pools for this process: open the first session inside.

    ``ZENOH_RUNTIME`` set by the user wins; Zenoh reads it once, when its runtime starts,
    so a later session of another setting in the same process gets the first one. Only
    peers take it (what was measured: the cell on one machine); a router keeps Zenoh's
    pools (it serves many sessions: with one worker, a router of the three-router
    deployment of tests/system/test_netns.py stopped reading its sockets, its worker blocked),
    and so does a client of routers. The variable is removed again on leaving, so that the
    processes this one starts (a test's routers) do not inherit it.
    """
    ours = (cfg.runtime == "single_worker" and cfg.mode == "peer"
            and "ZENOH_RUNTIME" not in os.environ)
    if ours:
        os.environ["ZENOH_RUNTIME"] = SINGLE_WORKER_RUNTIME
    try:
        yield
    finally:
        if ours:
            os.environ.pop("ZENOH_RUNTIME", None)


def to_zenoh_config(cfg: ZenohConfig) -> zenoh.Config:
    """Build the `zenoh.Config` (zenoh 1.x keys) for ``cfg``; overrides are applied last."""
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(cfg.mode))
    conf.insert_json5("listen/endpoints", json.dumps(cfg.effective_listen))
    conf.insert_json5("connect/endpoints", json.dumps(cfg.connect))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(cfg.multicast_scouting))
    conf.insert_json5("scouting/gossip/enabled", json.dumps(cfg.gossip_scouting))
    conf.insert_json5("transport/shared_memory/enabled", json.dumps(cfg.shared_memory))
    for key, value in cfg.json5_overrides.items():
        _insert(conf, key, value)
    return conf
