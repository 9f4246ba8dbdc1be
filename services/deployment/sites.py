"""Two sites from one cell file: ``teleop up --config cell.toml --site operator|remote``.

The ``[sites.operator]`` and ``[sites.remote]`` tables of a cell file say where each
site's router listens and which router it joins; the site's two services are clients of
their own router (on this machine's loopback, the router's port). One file, two terminals
(or two machines)::

    teleop up --config cell.toml --site operator   # router, master-hw, master
    teleop up --config cell.toml --site remote     # router, slave, slave-hw

The defaults are a two-site cell on one machine's loopback (ports 7447 and 7448).
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Literal

from services.deployment.collect import Collector
from services.deployment.launch import (
    router_argv,
    service_argv,
    spawn,
    stop_all,
    wait_all,
    write_config,
)
from services.deployment.topology import client_of, router_of
from services.transport import Transport
from teleop_config.sites import SITE_SERVICES, SiteConfig

__all__ = ["run_site", "site_configs"]


def site_configs(config, site: Literal["operator", "remote"]):
    """``(router config, services config)`` of ``site`` (CellConfig values)."""
    spec: SiteConfig = getattr(config.sites, site)
    return (router_of(config, spec.router_listen, spec.router_connect),
            client_of(config, spec.client_endpoint))


def run_site(config, site: Literal["operator", "remote"], echo=print) -> int:
    """Start ``site``'s router and its two services, watch the cell's telemetry through that
    router, and stop everything when the services end (or on Ctrl-C). Prints each service's
    exit code and whether the cell's records arrived complete; 0 when all went well."""
    router_cfg, services_cfg = site_configs(config, site)
    collector = Collector(config)
    with tempfile.TemporaryDirectory(prefix=f"teleop-{site}-") as tmp:
        router = spawn(f"{site}-router",
                       router_argv(write_config(Path(tmp) / "router.json", router_cfg),
                                   f"{site}-router"), echo=echo)
        if not router.wait_line("listening on", 20.0):
            echo(f"error: the {site} router did not start: " + " | ".join(router.tail(5)))
            router.stop()
            return 1
        path = write_config(Path(tmp) / "services.json", services_cfg)
        procs = []
        try:
            with Transport(services_cfg.transport) as transport:
                collector.attach(transport, config)
                procs = [spawn(name, service_argv(name, path), echo=echo)
                         for name in SITE_SERVICES[site]]
                wait_all(procs, timeout=config.run.startup_timeout_s + 3600.0)
                collector.drain(timeout=2.0)
        except KeyboardInterrupt:
            echo(f"{site}: stopping")
        finally:
            codes = stop_all(procs)
            router.stop()
    for name, code in codes.items():
        echo(f"{name}: exit {code}")
    timeouts = {name: final.get("lockstep_timeouts") for name, final in
                sorted(collector.finals.items())}
    complete = collector.complete()
    echo(f"cell {config.cell}: records {'complete' if complete else 'incomplete'}; "
         f"lockstep timeouts {timeouts}")
    return 0 if complete and all(code == 0 for code in codes.values()) else 1
