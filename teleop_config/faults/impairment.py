"""One entry of ``CellConfig.impairments``: a network impairment, a process fault or an
emergency stop, told apart by ``kind`` (docs/faults.md).

The configuration's section model of the fault layer: it imports the model modules only.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from teleop_config.faults.estop_entry import EStopEntry
from teleop_config.faults.models import (
    Blackout,
    BurstLoss,
    Corrupt,
    Delay,
    Duplicate,
    Jitter,
    Loss,
    RateLimit,
    Reorder,
    Stall,
)
from teleop_config.faults.process import Freeze, Kill, Restart

__all__ = ["Impairment"]

#: One entry of ``CellConfig.impairments``: a network impairment, a process fault or an
#: emergency stop.
Impairment = Annotated[
    Delay | Jitter | Loss | BurstLoss | Duplicate | Reorder | Corrupt | Blackout | Stall
    | RateLimit | Kill | Freeze | Restart | EStopEntry,
    Field(discriminator="kind"),
]
