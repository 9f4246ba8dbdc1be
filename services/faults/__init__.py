"""Scripted fault and latency injection (docs/faults.md).

* Network impairments of one stream at its receiver(s) — delay, jitter, loss, bursty loss
  (Gilbert-Elliott), duplication, reordering, bit corruption, blackout, delivery stall,
  rate limit — run
  inside the receiving service as the ``channel`` of its inbox
  (:func:`build_channel`, called by ``services.procs.channels.channel_for``).
* Process faults — kill, freeze, restart — start inside the faulted service at an exact
  tick and are completed by the orchestrator's ``control`` hook (:func:`fault_control`).
* The emergency stop — pressed and cleared at exact ticks (:class:`EStopEntry`), acted on
  by both hardware services as they act on ``teleop estop``.

Both kinds are entries of ``CellConfig.impairments`` (:data:`Impairment`, told apart by
``kind``). In lockstep every decision is a pure function of (seed, stream, message tick).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from services.faults.channel import LOST, build_channel
from services.faults.counts import expected_injections
from services.faults.estop_entry import EStopEntry
from services.faults.models import (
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
    StreamImpairment,
)
from services.faults.plan import Decision, StreamPlan
from services.faults.process import Freeze, Kill, ProcessFault, Restart, fault_control

__all__ = [
    "LOST",
    "Blackout",
    "BurstLoss",
    "Corrupt",
    "Decision",
    "Delay",
    "Duplicate",
    "EStopEntry",
    "Freeze",
    "Impairment",
    "Jitter",
    "Kill",
    "Loss",
    "ProcessFault",
    "RateLimit",
    "Reorder",
    "Restart",
    "Stall",
    "StreamImpairment",
    "StreamPlan",
    "build_channel",
    "expected_injections",
    "fault_control",
]

#: One entry of ``CellConfig.impairments``: a network impairment, a process fault or an
#: emergency stop.
Impairment = Annotated[
    Delay | Jitter | Loss | BurstLoss | Duplicate | Reorder | Corrupt | Blackout | Stall
    | RateLimit | Kill | Freeze | Restart | EStopEntry,
    Field(discriminator="kind"),
]
