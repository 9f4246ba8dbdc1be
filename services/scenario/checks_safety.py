"""Assertions on the safety machine: HOLD/FADE latency, re-engagement, limits, states.

Latencies are in ticks (``ticks``, or ``ms`` converted at ``run.rate_hz``) from the start
(HOLD, FADE) or the end (re-engagement) of a timeline event.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import NonNegativeFloat, NonNegativeInt, model_validator

from services.scenario.assert_base import AssertionResult, Base
from teleop_config.faults.timing import one_of, to_ticks
from teleop_core.kinematics import kraft_master, slave_arm
from teleop_core.safety.states import SafetyState

__all__ = ["AllFinite", "EngageSteps", "FadeWithin", "HoldWithin", "ReengagedWithin", "StateAtEnd",
           "TorqueWithinLimits", "Transitions"]


class _Latency(Base):
    event: str
    ticks: NonNegativeInt | None = None
    ms: NonNegativeFloat | None = None

    @model_validator(mode="after")
    def _one(self):
        one_of(self, "ticks", "ms", required=True)
        return self

    def limit(self, ctx) -> int:
        return to_ticks(self.ticks, self.ms, ctx.rate_hz)

    def _first(self, ctx, side: str, changes: tuple[str, ...], after: int | None):
        if after is None:
            return None
        hits = [t for t, c in ctx.transitions(side) if t >= after and c in changes]
        return hits[0] if hits else None


class HoldWithin(_Latency):
    """The slave enters HOLD within ``ticks`` of the event's start."""

    kind: Literal["hold_within"] = "hold_within"

    def evaluate(self, ctx) -> AssertionResult:
        start = ctx.event(self.event).start
        t = self._first(ctx, "slave", ("ENGAGED->HOLD",), start)
        value = None if t is None else t - start
        return self.result(value is not None and value <= self.limit(ctx), value,
                           self.limit(ctx))


class FadeWithin(_Latency):
    """The master starts fading its reflected force within ``ticks`` of the event's start."""

    kind: Literal["fade_within"] = "fade_within"

    def evaluate(self, ctx) -> AssertionResult:
        start = ctx.event(self.event).start
        t = self._first(ctx, "master", ("ENGAGED->FADE", "ALIGNING->FADE"), start)
        value = None if t is None else t - start
        return self.result(value is not None and value <= self.limit(ctx), value,
                           self.limit(ctx))


class ReengagedWithin(_Latency):
    """After the event ends the slave goes HOLD → ENGAGED within ``ticks``, and the
    coupling error |e_s| at that tick is at most ``step_mm`` (no jump)."""

    kind: Literal["reengaged_within"] = "reengaged_within"
    step_mm: NonNegativeFloat = 1.0

    def evaluate(self, ctx) -> AssertionResult:
        end = ctx.event(self.event).end
        t = self._first(ctx, "slave", ("HOLD->ENGAGED",), end)
        bound = {"ticks": self.limit(ctx), "step_mm": self.step_mm}
        if t is None:
            return self.result(False, {"ticks": None, "step_mm": None, "end": end}, bound)
        step = float(np.linalg.norm(ctx.records["e_s"][t, :3]) * 1000.0)
        value = {"ticks": t - end, "step_mm": round(step, 4)}
        return self.result(t - end <= self.limit(ctx) and step <= self.step_mm, value, bound)


class EngageSteps(Base):
    """At every HOLD → ENGAGED of the slave (after ``from_tick``), |e_s| ≤ ``step_mm``;
    ``min_count``: at least this many re-engagements happened."""

    kind: Literal["engage_steps"] = "engage_steps"
    step_mm: NonNegativeFloat = 1.0
    from_tick: NonNegativeInt = 0
    min_count: NonNegativeInt = 0

    def evaluate(self, ctx) -> AssertionResult:
        ticks = [t for t, c in ctx.transitions("slave")
                 if c == "HOLD->ENGAGED" and t >= self.from_tick]
        steps = [float(np.linalg.norm(ctx.records["e_s"][t, :3]) * 1000.0) for t in ticks]
        worst = max(steps, default=0.0)
        value = {"count": len(ticks), "max_step_mm": round(worst, 4)}
        ok = len(ticks) >= self.min_count and worst <= self.step_mm
        return self.result(ok, value, {"count": f">= {self.min_count}",
                                       "max_step_mm": self.step_mm})


class TorqueWithinLimits(Base):
    """No commanded joint torque above the arm's effort limit, at any tick."""

    kind: Literal["torque_within_limits"] = "torque_within_limits"
    side: Literal["both", "master", "slave"] = "both"

    def evaluate(self, ctx) -> AssertionResult:
        ratios = []
        for side, model in (("master", kraft_master()), ("slave", slave_arm())):
            if self.side in ("both", side):
                limit = model.effort_limit_nm
                tau = ctx.records[f"tau_{side[0]}"][:, limit > 0]
                ratios.append(float(np.max(np.abs(tau) / limit[limit > 0])))
        value = max(ratios)
        return self.result(value <= 1.0 + 1e-9, round(value, 6), 1.0)


class AllFinite(Base):
    """No NaN or infinity anywhere in the records."""

    kind: Literal["all_finite"] = "all_finite"

    def evaluate(self, ctx) -> AssertionResult:
        bad = sum(int(np.size(a) - np.count_nonzero(np.isfinite(a)))
                  for a in ctx.records.arrays.values() if a.dtype.kind == "f")
        return self.result(bad == 0, bad, 0)


class StateAtEnd(Base):
    """The side's safety state on the last tick."""

    kind: Literal["state_at_end"] = "state_at_end"
    side: Literal["master", "slave"]
    state: Literal["INIT", "ALIGNING", "ENGAGED", "HOLD", "FADE", "CLUTCH", "ESTOP"]

    def evaluate(self, ctx) -> AssertionResult:
        value = SafetyState(int(ctx.records[f"state_{self.side[0]}"][-1])).name
        return self.result(value == self.state, value, self.state)


class Transitions(Base):
    """The side's safety transitions over the run are exactly ``changes``."""

    kind: Literal["transitions"] = "transitions"
    side: Literal["master", "slave"]
    changes: list[str]

    def evaluate(self, ctx) -> AssertionResult:
        value = [c for _, c in ctx.transitions(self.side)]
        return self.result(value == self.changes, value, self.changes)
