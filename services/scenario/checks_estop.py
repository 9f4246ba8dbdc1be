"""Assertions on the emergency stop: what each hardware service latched, and when."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from services.scenario.assert_base import AssertionResult, Base

__all__ = ["EStopLatched"]

HARDWARE = ("master-hw", "slave-hw")


class EStopLatched(Base):
    """Both hardware services were latched exactly over the ``estop`` event's ticks
    ``[press, clear)`` and at no other tick (their final reports' ``estop.latched_ticks``);
    ``cleared = false``: the clear must have been refused (latched from the press to the
    end of the run, with at least one refusal)."""

    kind: Literal["estop_latched"] = "estop_latched"
    event: str = Field(min_length=1)
    cleared: bool = True

    def evaluate(self, ctx) -> AssertionResult:
        ev = ctx.event(self.event)
        expected = [[ev.start, ev.end if self.cleared else None]]
        value, ok = {}, True
        for hw in HARDWARE:
            report = ctx.run.finals.get(hw, {}).get("estop", {})
            value[hw] = report.get("latched_ticks")
            ok = ok and value[hw] == expected
            if not self.cleared:
                ok = ok and report.get("refused_clears", 0) > 0
        return self.result(ok, value, expected)
