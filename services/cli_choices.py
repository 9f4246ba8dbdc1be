"""The choices of the command-line flags (the help lists them; typer refuses others by name).

Shared by ``services.cli`` and the command groups it mounts (``services.scenario.cli``).
"""

from __future__ import annotations

from enum import StrEnum

from sim_hw.motions import MOTIONS

__all__ = ["Clock", "Motion", "Orientation", "Site", "Viewer", "plain"]

#: The operator's motions of sim_hw.motions.
Motion = StrEnum("Motion", {name: name for name in MOTIONS})


Orientation = StrEnum("Orientation", ["euler_params", "euler_zyz"])
Clock = StrEnum("Clock", ["sim", "realtime"])
Site = StrEnum("Site", ["operator", "remote"])
Viewer = StrEnum("Viewer", ["spawn", "web"])


def plain(value):
    """A choice as its string (the config and the scenarios take strings); others as given."""
    return value.value if isinstance(value, StrEnum) else value
