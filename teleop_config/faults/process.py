"""Process faults as configured: kill (SIGKILL), freeze (SIGSTOP, SIGCONT after a while),
restart. Carried out by :mod:`services.faults.process` (docs/faults.md)."""

from __future__ import annotations

from typing import Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    model_validator,
)

from teleop_config.faults.timing import one_of, to_ticks

__all__ = ["Freeze", "Kill", "ProcessFault", "Restart"]

ServiceName = Literal["master-hw", "master", "slave", "slave-hw"]


class ProcessFault(BaseModel):
    """A fault of ``service`` at ``at_tick`` (or ``at_s`` seconds of its loop time)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str | None = Field(default=None, min_length=1, max_length=64)
    service: ServiceName
    at_tick: NonNegativeInt | None = None
    at_s: NonNegativeFloat | None = None

    @model_validator(mode="after")
    def _when(self):
        one_of(self, "at_tick", "at_s", required=True)
        return self

    def at(self, rate_hz: float) -> int:
        return to_ticks(self.at_tick, None if self.at_s is None else self.at_s * 1e3, rate_hz)

    @property
    def label(self) -> str:
        return self.name or self.kind


class Kill(ProcessFault):
    kind: Literal["kill"] = "kill"


class Freeze(ProcessFault):
    """SIGSTOP at the tick, SIGCONT ``duration_s`` seconds of wall time later. Zenoh's
    10 s lease does not notice a short freeze; only the application watchdog can."""

    kind: Literal["freeze"] = "freeze"
    duration_s: PositiveFloat


class Restart(ProcessFault):
    """SIGKILL at the tick, then a new process once the other site's hardware has run
    ``down_ticks`` more ticks (up to the polling granularity, see the module docstring)."""

    kind: Literal["restart"] = "restart"
    down_ticks: PositiveInt = 500
