"""Assertions on values: a statistic of a per-tick quantity over a window, summary metrics."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from services.scenario.assert_base import AssertionResult, Base, Window
from services.scenario.signals import QUANTITIES, STATISTICS, quantity, statistic
from services.summary import THRESHOLDS

__all__ = ["Metric", "Signal"]


class Signal(Base):
    """A ``statistic`` of a per-tick ``quantity`` over a ``window`` is ≤ ``max`` / ≥ ``min``
    (see :mod:`services.scenario.signals` for the quantities)."""

    kind: Literal["signal"] = "signal"
    quantity: str
    statistic: Literal["max", "min", "mean", "rms", "std", "p2p"] = "max"
    max: float | None = None
    min: float | None = None
    window: Window = Field(default_factory=Window)

    @model_validator(mode="after")
    def _check(self):
        if self.quantity not in QUANTITIES:
            raise ValueError(f"quantity: unknown {self.quantity!r}; known: {sorted(QUANTITIES)}")
        if self.max is None and self.min is None:
            raise ValueError("max or min: give at least one bound")
        assert self.statistic in STATISTICS
        return self

    def title(self) -> str:
        return self.name or f"{self.statistic} {self.quantity}"

    def evaluate(self, ctx) -> AssertionResult:
        ticks = self.window.ticks(ctx)
        if ticks.size == 0:
            return self.result(False, None, {"max": self.max, "min": self.min, "ticks": 0})
        value = statistic(self.statistic, quantity(self.quantity, ctx.records.arrays,
                                                   slice(ticks[0], ticks[-1] + 1)))
        ok = (self.max is None or value <= self.max) and (self.min is None or value >= self.min)
        bound = {k: v for k, v in (("max", self.max), ("min", self.min)) if v is not None}
        return self.result(ok, round(value, 6), bound)


class Metric(Base):
    """A summary metric (``services.summary``) is ≤ ``max`` (default: its THRESHOLDS entry)."""

    kind: Literal["metric"] = "metric"
    metric: str
    max: float | None = None

    def title(self) -> str:
        return self.name or self.metric

    def evaluate(self, ctx) -> AssertionResult:
        bound = self.max if self.max is not None else THRESHOLDS.get(self.metric)
        value = ctx.summary["metrics"].get(self.metric)
        ok = value is not None and bound is not None and value <= bound
        return self.result(ok, None if value is None else round(value, 6), bound)
