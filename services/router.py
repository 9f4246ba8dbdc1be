"""``teleop run router``: a Zenoh router that joins the sites (DESIGN.md, processes and sites).

The router is an ordinary :class:`~services.transport.Transport` kept open in ``router`` mode:
it listens on the configured endpoints, routes between its clients and other routers, and
announces itself with the presence token ``<prefix>/<cell>/system/presence/<name>``. It runs
until SIGINT/SIGTERM (or ``stop`` is set) and then closes its session.

Configuration comes from the cell's ``[transport]`` section (:class:`ZenohConfig`):

* ``mode`` is forced to ``router``. A config written for a service (``client``/``peer``) has
  ``connect`` endpoints that point at this router, so they are dropped in that case; a
  ``router`` config keeps them (a site router connecting to the central one).
* ``listen`` (``None``: ``tcp/127.0.0.1:7447``); multicast scouting stays off unless the
  config turns it on; ``json5_overrides`` (TLS, access control, ``connect/retry``) as given.
* ``certs_dir`` (optional): TLS with mutual authentication and, with ``acl``, the default
  access policy of :mod:`services.security` for ``cells`` (listen endpoints must be ``tls/``).

Deployment recipes: docs/deployment.md.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

import zenoh

from services.security import default_policy, router_config
from services.stopping import install
from services.transport import Transport, ZenohConfig
from teleop_config.cell import ConfigError, load_config, with_updates

__all__ = ["cli", "main", "router_zenoh_config"]

log = logging.getLogger(__name__)

#: The presence side of routers (and of anything that is not one arm's process).
SIDE = "system"
#: Environment variable naming the router when ``name`` is not given (compose.yaml).
NAME_ENV = "TELEOP_ROUTER_NAME"


def router_zenoh_config(
    config,
    *,
    listen: Sequence[str] | None = None,
    certs_dir: str | Path | None = None,
    acl: bool = True,
    cells: Sequence[str] | None = None,
) -> ZenohConfig:
    """The router's :class:`ZenohConfig` from a cell config (see the module docstring).

    ``listen`` replaces the configured listen endpoints; ``cells`` (default: the config's
    cell) are the cells the access policy covers when ``certs_dir`` is given.
    """
    tr: ZenohConfig = config.transport
    update: dict = {"mode": "router"}
    if tr.mode != "router":
        update["connect"] = []
        if tr.connect:
            log.info("router: ignoring the service endpoints connect=%s of a %s config",
                     tr.connect, tr.mode)
    if listen is not None:
        update["listen"] = list(listen)
    out = ZenohConfig.model_validate({**tr.model_dump(), **update})
    if certs_dir is None:
        return out
    secure = router_config(
        certs_dir,
        out.effective_listen,
        policy=default_policy() if acl else None,
        prefix=out.prefix,
        cells=list(cells or [out.cell]),
        extra=out.json5_overrides,
    )
    return with_updates(secure, connect=out.connect, cell=out.cell)


def _install_signals(stop: threading.Event, name: str):
    """SIGINT/SIGTERM set ``stop`` without a lock in the handler; a second one while
    stopping is ignored and the process exits within the grace (services.stopping). Signal
    handlers can only be set from the main thread (tests: pass ``stop``)."""
    return install(stop, name=f"router {name}")


def main(
    config,
    *,
    name: str | None = None,
    listen: Sequence[str] | None = None,
    certs_dir: str | Path | None = None,
    acl: bool = True,
    cells: Sequence[str] | None = None,
    stop: threading.Event | None = None,
    on_ready: Callable[[Transport], None] | None = None,
) -> int:
    """Run the router until SIGINT/SIGTERM or ``stop``; 0 on a clean stop, 1 if it cannot
    open (for instance its port is taken). ``on_ready(transport)`` runs once it listens.

    ``name`` (presence ``system/presence/<name>``) defaults to ``$TELEOP_ROUTER_NAME``, else
    ``router``: give each router of a deployment its own.
    """
    name = name or os.environ.get(NAME_ENV) or "router"
    stop = stop if stop is not None else threading.Event()
    handle = _install_signals(stop, name)
    try:
        return _serve(config, name, listen, certs_dir, acl, cells, stop, on_ready)
    finally:
        if handle is not None:
            handle.uninstall()


def _serve(config, name, listen, certs_dir, acl, cells, stop, on_ready) -> int:
    zconf = router_zenoh_config(config, listen=listen, certs_dir=certs_dir, acl=acl,
                                cells=cells)
    transport = Transport(zconf)
    try:
        transport.open()
    except zenoh.ZError as exc:
        log.error("router %s: cannot open on %s: %s", name, zconf.effective_listen, exc)
        return 1
    try:
        token = transport.declare_presence(SIDE, name)
        transport.watch_presence(
            on_join=lambda who: log.info("joined: %s", who),
            on_leave=lambda who: log.info("left: %s", who),
        )
        log.info("router %s (zid %s) listening on %s, connecting to %s, cell %s/%s",
                 name, transport.zid, zconf.effective_listen, zconf.connect or "-",
                 zconf.prefix, zconf.cell)
        if on_ready is not None:
            on_ready(transport)
        stop.wait()
        log.info("router %s stopping", name)
        token.undeclare()
    finally:
        transport.close()
    log.info("router %s stopped", name)
    return 0


def cli(argv: list[str] | None = None) -> int:
    """``python -m services.router --config FILE [--name N] [--listen EP]... [--certs DIR]``."""
    parser = argparse.ArgumentParser(prog="python -m services.router", description=__doc__
                                     .splitlines()[0])
    parser.add_argument("--config", default=None, help="TOML (or JSON) cell configuration")
    parser.add_argument("--name", default=None,
                        help=f"presence name (system/presence/N); default ${NAME_ENV} or router")
    parser.add_argument("--listen", action="append", default=None,
                        help="listen endpoint (repeatable); replaces transport.listen")
    parser.add_argument("--certs", default=None, help="certificate directory: TLS + mTLS")
    parser.add_argument("--no-acl", action="store_true", help="with --certs: no access control")
    parser.add_argument("--cell", action="append", default=None,
                        help="cells the access policy covers (repeatable)")
    args = parser.parse_args(argv)
    label = args.name or os.environ.get(NAME_ENV) or "router"
    logging.basicConfig(level=logging.INFO, format=f"%(levelname)s {label}: %(message)s")
    try:
        config = load_config(args.config)
        return main(config, name=args.name, listen=args.listen, certs_dir=args.certs,
                    acl=not args.no_acl, cells=args.cell)
    except (ConfigError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(cli())
