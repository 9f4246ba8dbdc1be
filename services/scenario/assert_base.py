"""What every assertion shares: its result, its name and ``known_failure``, its forms per
clock, a window.

``known_failure = "why"`` marks a property the current system is known to miss: it is
evaluated and reported (``XFAIL``) but does not fail the scenario — unless it passes, which
fails the scenario (``XPASS``) so that the annotation is removed once the system is fixed.

``realtime = { ... }`` (or ``sim = { ... }``) replaces fields of the assertion when the run
is on that clock — ``realtime = { statistic = "median", max = 7 }`` — and ``realtime = {
skip = "why" }`` leaves it out on that clock (reported ``SKIP`` with the reason). Exact
tick counts are lockstep properties; a realtime run on a shared machine has its own
tolerances, written next to the lockstep bound so that both are read together.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    NonNegativeInt,
    PositiveInt,
    ValidationError,
    model_validator,
)

from sim_hw.motions import PHASES

__all__ = ["AssertionResult", "Base", "Window"]


CLOCKS = ("sim", "realtime")


@dataclass(frozen=True)
class AssertionResult:
    name: str
    passed: bool | None  # None: skipped on this clock
    value: Any
    bound: Any
    known_failure: str | None = None
    skipped: str | None = None

    @property
    def verdict(self) -> str:
        if self.skipped is not None:
            return "SKIP"
        if self.known_failure is None:
            return "PASS" if self.passed else "FAIL"
        return "XPASS" if self.passed else "XFAIL"

    @property
    def ok(self) -> bool:
        """Does not fail the scenario: a pass, a skip, or a known failure that still fails."""
        if self.skipped is not None:
            return True
        return self.passed != (self.known_failure is not None)

    def as_json(self) -> dict:
        out = {"name": self.name, "passed": self.passed, "value": self.value,
               "bound": self.bound}
        if self.known_failure is not None:
            out["known_failure"] = self.known_failure
        if self.skipped is not None:
            out["skipped"] = self.skipped
        return out


class Base(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str | None = Field(default=None, min_length=1, max_length=80)
    known_failure: str | None = Field(default=None, min_length=1)
    sim: dict[str, Any] | None = None
    realtime: dict[str, Any] | None = None

    def title(self) -> str:
        return self.name or self.kind

    @model_validator(mode="after")
    def _check_forms(self):
        for clock in CLOCKS:
            try:
                self.on_clock(clock)
            except ValidationError as exc:
                fields = "; ".join(f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}"
                                   for e in exc.errors())
                raise ValueError(f"{clock}: {fields}") from None
        return self

    def on_clock(self, clock: str) -> Base | str:
        """This assertion as evaluated on ``clock``, or the reason it is skipped there."""
        form = getattr(self, clock)
        if not form:
            return self
        if "skip" in form:
            reason = form["skip"]
            if set(form) != {"skip"} or not isinstance(reason, str) or not reason:
                raise ValueError(f"{clock}.skip: give only a reason (a string), got {form}")
            return reason
        data = self.model_dump(exclude={"sim", "realtime"}, exclude_none=True)
        return type(self).model_validate({**data, **form})

    def evaluate_on(self, ctx) -> AssertionResult:
        """:meth:`evaluate` in the form of the run's clock (or a SKIP result)."""
        form = self.on_clock(ctx.config.run.clock)
        if isinstance(form, str):
            return AssertionResult(self.title(), None, None, None, self.known_failure, form)
        return form.evaluate(ctx)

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
