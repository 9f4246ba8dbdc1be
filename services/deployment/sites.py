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

from pydantic import BaseModel, ConfigDict, Field, field_validator

from services.deployment.launch import (
    router_argv,
    service_argv,
    spawn,
    stop_all,
    wait_all,
    write_config,
)
from services.transport import Transport
from services.transport.config import validate_endpoint

__all__ = ["SITE_SERVICES", "SiteConfig", "SitesConfig", "site_configs"]

#: The services each site runs, in start order (the hardware first).
SITE_SERVICES: dict[str, tuple[str, ...]] = {"operator": ("master-hw", "master"),
                                              "remote": ("slave-hw", "slave")}


class SiteConfig(BaseModel):
    """Where one site's router listens and what it joins."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    #: This site's router; its services connect to ``tcp/127.0.0.1:<port of the first>``.
    router_listen: list[str] = Field(min_length=1)
    #: Routers of the other site this one joins (one side of the link is enough).
    router_connect: list[str] = Field(default_factory=list)

    @field_validator("router_listen", "router_connect")
    @classmethod
    def _endpoints(cls, value: list[str]) -> list[str]:
        for endpoint in value:
            validate_endpoint(endpoint)
        return value

    @property
    def client_endpoint(self) -> str:
        """The endpoint this site's services connect to: the router's port on loopback."""
        protocol, _, address = self.router_listen[0].partition("/")
        return f"{protocol}/127.0.0.1:{address.rsplit(':', 1)[1]}"


class SitesConfig(BaseModel):
    """The two sites of a cell (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    operator: SiteConfig = SiteConfig(router_listen=["tcp/127.0.0.1:7447"])
    remote: SiteConfig = SiteConfig(router_listen=["tcp/127.0.0.1:7448"],
                                    router_connect=["tcp/127.0.0.1:7447"])


def site_configs(config, site: Literal["operator", "remote"]):
    """``(router config, services config)`` of ``site`` (CellConfig values)."""
    # topology and collect import services.config, which imports this module
    from services.deployment.topology import client_of, router_of

    spec: SiteConfig = getattr(config.sites, site)
    return (router_of(config, spec.router_listen, spec.router_connect),
            client_of(config, spec.client_endpoint))


def run_site(config, site: Literal["operator", "remote"], echo=print) -> int:
    """Start ``site``'s router and its two services, watch the cell's telemetry through that
    router, and stop everything when the services end (or on Ctrl-C). Prints each service's
    exit code and whether the cell's records arrived complete; 0 when all went well."""
    from services.deployment.collect import Collector  # imports services.config (a cycle)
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
