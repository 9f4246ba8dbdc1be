"""The two sites' routers in a cell file: the ``[sites.operator]`` and ``[sites.remote]``
tables (``teleop up --site``, :mod:`services.deployment.sites`).

A leaf: ``teleop_config.cell`` imports it; it imports only the transport's endpoint check.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, field_validator

from teleop_config.transport import validate_endpoint

__all__ = ["SITE_SERVICES", "SiteConfig", "SitesConfig"]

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
