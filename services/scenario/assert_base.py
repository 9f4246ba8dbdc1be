"""What every assertion shares: its result, its name and ``known_failure``, a window.

``known_failure = "why"`` marks a property the current system is known to miss: it is
evaluated and reported (``XFAIL``) but does not fail the scenario — unless it passes, which
fails the scenario (``XPASS``) so that the annotation is removed once the system is fixed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, NonNegativeInt, PositiveInt, model_validator

from sim_hw.scenarios import PHASES

__all__ = ["AssertionResult", "Base", "Window"]


@dataclass(frozen=True)
class AssertionResult:
    name: str
    passed: bool
    value: Any
    bound: Any
    known_failure: str | None = None

    @property
    def verdict(self) -> str:
        if self.known_failure is None:
            return "PASS" if self.passed else "FAIL"
        return "XPASS" if self.passed else "XFAIL"

    @property
    def ok(self) -> bool:
        """Does not fail the scenario: a pass, or a known failure that still fails."""
        return self.passed != (self.known_failure is not None)

    def as_json(self) -> dict:
        out = {"name": self.name, "passed": self.passed, "value": self.value,
               "bound": self.bound}
        if self.known_failure is not None:
            out["known_failure"] = self.known_failure
        return out


class Base(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str | None = Field(default=None, min_length=1, max_length=80)
    known_failure: str | None = Field(default=None, min_length=1)

    def title(self) -> str:
        return self.name or self.kind

    def result(self, passed: bool, value, bound) -> AssertionResult:
        return AssertionResult(self.title(), bool(passed), value, bound, self.known_failure)


class Window(BaseModel):
    """Ticks an assertion looks at: ``from_tick``/``to_tick``, or an operator ``phase``, or
    an ``event``'s ``edge`` (start or end) + ``offset_ticks`` for ``for_ticks`` (default:
    to the event's end when counting from its start, else to the end of the run)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    from_tick: NonNegativeInt | None = None
    to_tick: PositiveInt | None = None
    phase: str | None = None
    event: str | None = None
    edge: Literal["start", "end"] = "start"
    offset_ticks: int = 0
    for_ticks: PositiveInt | None = None

    @model_validator(mode="after")
    def _check(self):
        if self.phase is not None and self.phase not in PHASES:
            raise ValueError(f"phase: must be one of {PHASES}, got {self.phase!r}")
        if self.event is not None and self.phase is not None:
            raise ValueError("event, phase: give one of them, not both")
        return self

    def ticks(self, ctx) -> np.ndarray:
        n = ctx.n
        if self.phase is not None:
            return np.nonzero(ctx.records.phase == self.phase)[0]
        lo, hi = self.from_tick or 0, self.to_tick or n
        if self.event is not None:
            ev = ctx.event(self.event)
            edge = ev.start if self.edge == "start" else (ev.end if ev.end is not None else n)
            lo = edge + self.offset_ticks
            hi = n
            if self.for_ticks is not None:
                hi = lo + self.for_ticks
            elif self.edge == "start" and ev.end is not None:
                hi = ev.end
        return np.arange(max(lo, 0), min(hi, n))
