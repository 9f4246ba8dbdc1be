"""The choices of the command-line flags (the help lists them; typer refuses others by name).

Shared by ``services.cli`` and the command groups it mounts (``services.scenario.cli``).
"""

from __future__ import annotations

from enum import StrEnum

from sim_hw.scenarios import SCENARIOS

__all__ = ["Clock", "Orientation", "Scenario", "Site", "Viewer", "plain"]

#: The operator scenarios of sim_hw.scenarios.
Scenario = StrEnum("Scenario", {name: name for name in SCENARIOS})


class Orientation(StrEnum):
    euler_params = "euler_params"
    euler_zyz = "euler_zyz"


class Clock(StrEnum):
    sim = "sim"
    realtime = "realtime"


class Site(StrEnum):
    operator = "operator"
    remote = "remote"


class Viewer(StrEnum):
    spawn = "spawn"
    web = "web"


def plain(value):
    """A choice as its string (the config and the scenarios take strings); others as given."""
    return value.value if isinstance(value, StrEnum) else value
