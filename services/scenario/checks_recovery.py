"""Assertions on how the cell comes back from an outage: how many safety transitions it
cost, how soon a quantity is back at its value from before, and the step the slave takes
at each re-engagement, measured against the equilibrium it returns to.

Latencies are in ticks (``ticks``, or ``ms`` converted at ``run.rate_hz``) from the end of
a timeline event.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, NonNegativeFloat, NonNegativeInt, PositiveInt, model_validator

from services.scenario.assert_base import AssertionResult, Base, Window
from services.scenario.signals import QUANTITIES, SOURCES, quantity
from teleop_config.faults.timing import one_of, to_ticks

__all__ = ["RecoversWithin", "ReengageSteps", "TransitionCount"]

_STATES = ("INIT", "ALIGNING", "ENGAGED", "HOLD", "FADE", "CLUTCH", "ESTOP")


class TransitionCount(Base):
    """The side's safety transitions in the ``window`` (default: the whole run) — all of
    them, or those into the state ``into`` — number between ``min`` and ``max``."""

    kind: Literal["transition_count"] = "transition_count"
    side: Literal["master", "slave"]
    into: Literal[_STATES] | None = None
    max: NonNegativeInt | None = None
    min: NonNegativeInt | None = None
    window: Window = Field(default_factory=Window)

    @model_validator(mode="after")
    def _bounded(self):
        if self.max is None and self.min is None:
            raise ValueError("max or min: give at least one bound")
        return self

    def title(self) -> str:
        into = "" if self.into is None else f" into {self.into}"
        return self.name or f"{self.side} transitions{into}"

    def evaluate(self, ctx) -> AssertionResult:
        ticks = self.window.ticks(ctx)
        lo, hi = (int(ticks[0]), int(ticks[-1])) if ticks.size else (0, -1)
        changes = [c for t, c in ctx.transitions(self.side) if lo <= t <= hi
                   and (self.into is None or c.endswith(f"->{self.into}"))]
        ok = (self.max is None or len(changes) <= self.max) and \
             (self.min is None or len(changes) >= self.min)
        bound = {k: v for k, v in (("min", self.min), ("max", self.max)) if v is not None}
        return self.result(ok, {"count": len(changes), "changes": changes}, bound)


class RecoversWithin(Base):
    """After the event ends, ``quantity`` is back within ``tolerance_pct`` of its mean over
    the ``reference_ticks`` before the event's start, and stays there for ``hold_ticks``,
    within ``ticks`` of the event's end (value: the latency, the reference, the value
    then)."""

    kind: Literal["recovers_within"] = "recovers_within"
    quantity: str
    event: str
    ticks: NonNegativeInt | None = None
    ms: NonNegativeFloat | None = None
    tolerance_pct: float = Field(default=10.0, gt=0.0, le=100.0)
    reference_ticks: PositiveInt = 100
    hold_ticks: PositiveInt = 100

    @model_validator(mode="after")
    def _check(self):
        one_of(self, "ticks", "ms", required=True)
        if self.quantity not in QUANTITIES:
            raise ValueError(f"quantity: unknown {self.quantity!r}; known: {sorted(QUANTITIES)}")
        return self

    def title(self) -> str:
        return self.name or f"{self.quantity} recovers"

    def evaluate(self, ctx) -> AssertionResult:
        ev = ctx.event(self.event)
        limit = to_ticks(self.ticks, self.ms, ctx.rate_hz)
        bound = {"ticks": limit, "tolerance_pct": self.tolerance_pct}
        if ev.end is None:
            return self.result(False, {"ticks": None, "why": "the event never ends"}, bound)
        n = ctx.n
        filled = np.ones(n, dtype=bool)
        for service in SOURCES.get(self.quantity, ()):
            filled &= ctx.filled(service)
        before = np.arange(max(ev.start - self.reference_ticks, 0), ev.start)
        before = before[filled[before]]
        if before.size == 0:
            return self.result(False, {"ticks": None, "why": "no reference ticks"}, bound)
        reference = float(np.mean(quantity(self.quantity, ctx.records.arrays, before)))
        after = np.arange(ev.end, n)
        values = quantity(self.quantity, ctx.records.arrays, after)
        inside = (np.abs(values - reference) <= abs(reference) * self.tolerance_pct / 100.0)
        inside |= ~filled[after]  # an unfilled row neither breaks nor makes a recovery
        t = _first_run(inside, self.hold_ticks)
        value = {"ticks": t, "reference": round(reference, 4),
                 "at": None if t is None else round(float(values[t]), 4)}
        return self.result(t is not None and t <= limit, value, bound)


def _first_run(mask: np.ndarray, length: int) -> int | None:
    """The first index from which ``mask`` holds for ``length`` entries (or to the end of
    the array, when that comes first), or None."""
    first, run = None, 0
    for i, ok in enumerate(mask.tolist()):
        if not ok:
            run = 0
            continue
        if run == 0:
            first = i
        run += 1
        if run >= length:
            return first
    return first if run > 0 else None


class ReengageSteps(Base):
    """At every HOLD → ENGAGED of the slave (after ``from_tick``), the coupling error
    differs by at most ``step_mm`` from the equilibrium the re-engagement returns to: the
    slave's error at its last ENGAGED tick when the master kept its mapping (no
    ``ALIGNING->ENGAGED`` of the master since that HOLD: in contact that error is the push),
    zero when it re-indexed. ``mapping`` (``kept``/``reindexed``): every re-engagement
    was of that kind; ``min_count``: at least that many."""

    kind: Literal["reengage_steps"] = "reengage_steps"
    step_mm: NonNegativeFloat = 1.0
    from_tick: NonNegativeInt = 0
    min_count: NonNegativeInt = 0
    mapping: Literal["any", "kept", "reindexed"] = "any"

    def evaluate(self, ctx) -> AssertionResult:
        slave = ctx.transitions("slave")
        indexed = [t for t, c in ctx.transitions("master") if c == "ALIGNING->ENGAGED"]
        e = ctx.records["e_s"]
        steps, kinds = [], []
        for i, (t, change) in enumerate(slave):
            if change != "HOLD->ENGAGED" or t < self.from_tick:
                continue
            held = [h for h, c in slave[:i] if c == "ENGAGED->HOLD"]
            h = held[-1] if held else 0
            kept = bool(held) and not any(h <= r <= t for r in indexed)
            ref = e[h - 1, :3] if kept and h > 0 else np.zeros(3)
            steps.append(float(np.linalg.norm(e[t, :3] - ref) * 1000.0))
            kinds.append("kept" if kept else "reindexed")
        worst = max(steps, default=0.0)
        value = {"count": len(steps), "kept": kinds.count("kept"),
                 "reindexed": kinds.count("reindexed"), "max_step_mm": round(worst, 4)}
        ok = len(steps) >= self.min_count and worst <= self.step_mm
        if self.mapping != "any":
            ok = ok and all(k == self.mapping for k in kinds)
        bound = {"count": f">= {self.min_count}", "max_step_mm": self.step_mm}
        if self.mapping != "any":
            bound["mapping"] = self.mapping
        return self.result(ok, value, bound)
