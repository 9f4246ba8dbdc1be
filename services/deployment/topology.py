"""Configurations of a deployment: services as clients of a router, routers joining routers.

The layout used across sites (docs/deployment.md)::

    operator site                      router host                       remote site
    master-hw ─┐                                                         ┌─ slave-hw
               ├─ site router ──tcp── central router ──tcp── site router ─┤
    master ────┘  (operator)                                  (remote)   └─ slave

Every service is a Zenoh *client* of the router of its own site, so a site keeps its own
loop (hardware ⇄ controller) when the link between the sites, or the central router, goes
away: the controllers then see a stale peer and go to HOLD / FADE, and re-engage when it
returns. (Measured with zenoh 1.10: a router does not forward between two *peers* that it
believes to be meshed, and a client of a router that goes away loses every other session —
also those of its own site — so the site router is what keeps a site whole.)

One machine, one site: the site router is not needed; every service connects to one router.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from teleop_config.cell import CellConfig

__all__ = [
    "CLIENT_OVERRIDES",
    "LOCKSTEP_OVERRIDES",
    "ROUTER_OVERRIDES",
    "client_of",
    "for_cell",
    "router_of",
]

#: Reconnect quickly after the router that a session connects to comes back.
RETRY: dict[str, Any] = {
    "period_init_ms": 200,
    "period_max_ms": 1000,
    "period_increase_factor": 2.0,
}
#: A client waits this long for its router at start-up (zenoh fails at once otherwise).
CLIENT_OVERRIDES: dict[str, Any] = {"connect/timeout_ms": 30000, "connect/retry": RETRY}
#: A router connecting to another one keeps retrying in the background anyway.
ROUTER_OVERRIDES: dict[str, Any] = {"connect/retry": RETRY}
#: Lockstep runs that must equal the reference bit for bit on a loaded machine: with
#: congestion control DROP, a put into a full queue waits only 1 ms (zenoh's default) before
#: the message is dropped. A controller that then receives the peer's *next* pose proceeds
#: with an older one (measured: 1 in ~5 two-cell runs at load 10-20 on 2 cores, age off by
#: one at a single tick; 0 in 12 with this override). Waiting up to 200 ms instead removes
#: that loss; not for realtime runs, where a frozen subscriber could then hold a put 200 ms.
LOCKSTEP_OVERRIDES: dict[str, Any] = {
    "transport/link/tx/queue/congestion_control/drop/wait_before_drop": 200_000,
}


def _with_transport(config: CellConfig, **fields) -> CellConfig:
    transport = config.transport.model_validate({**config.transport.model_dump(), **fields})
    return config.model_copy(update={"transport": transport})


def for_cell(config: CellConfig, cell: str) -> CellConfig:
    """``config`` for cell ``cell``: the cell name of the records' sender ids and of the keys.

    ``CellConfig.cell`` names senders (``<cell>/<service>``) and ``transport.cell`` the keys;
    a deployment of several cells sets both, or one cell's messages would be rejected by the
    other's filters.
    """
    return _with_transport(config, cell=cell).model_copy(update={"cell": cell})


def client_of(config: CellConfig, endpoints: str | Sequence[str],
              overrides: dict[str, Any] | None = None) -> CellConfig:
    """A service's config: a client of the router(s) at ``endpoints``."""
    connect = [endpoints] if isinstance(endpoints, str) else list(endpoints)
    merged = {**config.transport.json5_overrides, **CLIENT_OVERRIDES, **(overrides or {})}
    return _with_transport(config, mode="client", listen=None, connect=connect,
                           json5_overrides=merged)


def router_of(config: CellConfig, listen: Sequence[str], connect: Sequence[str] = (),
              overrides: dict[str, Any] | None = None) -> CellConfig:
    """A router's config: listening on ``listen``, joined to the routers at ``connect``."""
    merged = {**config.transport.json5_overrides, **(ROUTER_OVERRIDES if connect else {}),
              **(overrides or {})}
    return _with_transport(config, mode="router", listen=list(listen), connect=list(connect),
                           json5_overrides=merged)
