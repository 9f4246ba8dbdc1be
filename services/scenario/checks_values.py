"""Assertions on values: a statistic of a per-tick quantity over a window, summary metrics."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from services.scenario.assert_base import AssertionResult, Base, Window
from services.scenario.signals import QUANTITIES, SOURCES, quantity, statistic
from teleop_records.summary import THRESHOLDS

__all__ = ["Metric", "Signal"]


class Signal(Base):
    """A ``statistic`` of a per-tick ``quantity`` over a ``window`` is ≤ ``max`` / ≥ ``min``
    (see :mod:`services.scenario.signals` for the quantities). ``statistic = "all"``: every
    value of the window is within the bounds (the value reported is ``[lowest, highest]``)."""

    kind: Literal["signal"] = "signal"
    quantity: str
    statistic: Literal["max", "min", "mean", "median", "p99", "rms", "std", "p2p", "all"] = "max"
    max: float | None = None
    min: float | None = None
    window: Window = Field(default_factory=Window)

    @model_validator(mode="after")
    def _check(self):
        if self.quantity not in QUANTITIES:
            raise ValueError(f"quantity: unknown {self.quantity!r}; known: {sorted(QUANTITIES)}")
        if self.max is None and self.min is None:
            raise ValueError("max or min: give at least one bound")
        return self

    def title(self) -> str:
        return self.name or f"{self.statistic} {self.quantity}"

    def evaluate(self, ctx) -> AssertionResult:
        ticks = self.window.ticks(ctx)
        for service in SOURCES.get(self.quantity, ()):  # rows the controllers did fill
            ticks = ticks[ctx.filled(service)[ticks]]
        if ticks.size == 0:
            return self.result(False, None, {"max": self.max, "min": self.min, "ticks": 0})
        values = quantity(self.quantity, ctx.records.arrays, ticks)
        bound = {k: v for k, v in (("min", self.min), ("max", self.max)) if v is not None}
        if self.statistic == "all":
            lo, hi = float(values.min()), float(values.max())
            ok = (self.max is None or hi <= self.max) and (self.min is None or lo >= self.min)
            return self.result(ok, [round(lo, 6), round(hi, 6)], bound)
        value = statistic(self.statistic, values)
        ok = (self.max is None or value <= self.max) and (self.min is None or value >= self.min)
        return self.result(ok, round(value, 6), bound)


class Metric(Base):
    """A summary metric (``teleop_records.summary``) is ≤ ``max`` (default: its THRESHOLDS
    entry)."""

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
