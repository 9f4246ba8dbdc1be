"""The recovery assertions (services/scenario/checks_recovery.py) on stand-in runs: logic
only, each with a case that must fail. The closed-loop runs are the library's stall
scenarios (tests/services/test_scenario_library.py)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from pydantic import ValidationError

from services.scenario.checks_recovery import RecoversWithin, ReengageSteps, TransitionCount
from services.scenario.context import Event

N = 1000
STALL = Event("stall", 100, 160)


class _Records:
    def __init__(self, **arrays) -> None:
        self.arrays, self.n = arrays, N

    def __getitem__(self, key: str):
        return self.arrays[key]


def ctx(master=(), slave=(), **arrays):
    """A run of N ticks with these transitions ``(tick, change)`` and per-tick arrays."""
    arrays.setdefault("e_s", np.zeros((N, 6)))
    changes = {"master": list(master), "slave": list(slave)}
    return SimpleNamespace(n=N, rate_hz=1000.0, records=_Records(**arrays),
                           transitions=lambda side: changes[side],
                           event=lambda label: STALL, filled=lambda service: np.ones(N, bool))


START = [(1, "INIT->ALIGNING"), (2, "ALIGNING->ENGAGED")]
ONE_STALL = {"master": START + [(120, "ENGAGED->FADE"), (181, "FADE->ENGAGED")],
             "slave": [(4, "INIT->ENGAGED"), (120, "ENGAGED->HOLD"), (182, "HOLD->ENGAGED")]}


def test_transition_count_counts_all_or_into_one_state_in_a_window():
    run = ctx(**ONE_STALL)
    hold = TransitionCount(side="slave", into="HOLD", max=1)
    assert hold.evaluate(run).passed and hold.evaluate(run).value["count"] == 1
    after = {"event": "stall", "for_ticks": 500}
    per_side = TransitionCount(side="master", max=2, window=after)
    assert per_side.evaluate(run).passed, "start-up left out by the window"
    assert not TransitionCount(side="master", max=2).evaluate(run).passed, "with it: 4"
    cascade = ctx(master=ONE_STALL["master"] + [(183, "ENGAGED->FADE"), (190, "FADE->ALIGNING"),
                                                (191, "ALIGNING->ENGAGED")],
                  slave=ONE_STALL["slave"] + [(184, "ENGAGED->HOLD"), (193, "HOLD->ENGAGED")])
    assert not TransitionCount(side="master", into="FADE", max=1).evaluate(cascade).passed
    result = TransitionCount(side="slave", into="HOLD", max=1).evaluate(cascade)
    assert not result.passed and result.value["changes"] == ["ENGAGED->HOLD"] * 2
    with pytest.raises(ValidationError, match="max or min"):
        TransitionCount(side="slave")
    with pytest.raises(ValidationError, match="into"):
        TransitionCount(side="slave", into="HELD", max=1)


def _force(recovered_at: int | None, dip_at: int | None = None) -> np.ndarray:
    """16 N, 0 from the stall's start, a ramp back to 16 N completing at ``recovered_at``."""
    f = np.full(N, 16.0)
    f[STALL.start:] = 0.0
    if recovered_at is not None:
        ramp = np.arange(STALL.end, recovered_at)
        f[ramp] = 16.0 * (ramp - STALL.end) / (recovered_at - STALL.end)
        f[recovered_at:] = 16.0
    if dip_at is not None:
        f[dip_at: dip_at + 20] = 10.0
    wrench = np.zeros((N, 6))
    wrench[:, 0] = f
    return wrench


def test_recovers_within_finds_the_return_to_the_reference_band():
    check = RecoversWithin(quantity="contact_force_n", event="stall", ms=300.0)
    result = check.evaluate(ctx(wrench_s=_force(380)))
    # within 10 % from 14.4 N: 90 % of the 220-tick ramp, 198 ticks after the stall's end
    assert result.passed and result.value["ticks"] == 198 and result.value["reference"] == 16.0
    late = check.evaluate(ctx(wrench_s=_force(600)))
    assert not late.passed and late.value["ticks"] == 396
    dipped = check.evaluate(ctx(wrench_s=_force(380, dip_at=400)))
    assert dipped.value["ticks"] == 260, "back, out again within hold_ticks: the later return"
    tight = RecoversWithin(quantity="contact_force_n", event="stall", ticks=250)
    assert tight.evaluate(ctx(wrench_s=_force(380))).passed
    assert not tight.evaluate(ctx(wrench_s=_force(380, dip_at=400))).passed
    never = check.evaluate(ctx(wrench_s=_force(None)))
    assert not never.passed and never.value["ticks"] is None
    with pytest.raises(ValidationError, match="ticks or ms"):
        RecoversWithin(quantity="contact_force_n", event="stall")
    with pytest.raises(ValidationError, match="quantity"):
        RecoversWithin(quantity="push", event="stall", ticks=3)


def _errors(held_mm: float, back_mm: float) -> np.ndarray:
    """e_s: ``held_mm`` along x up to the HOLD (tick 120), ``back_mm`` from tick 182."""
    e = np.zeros((N, 6))
    e[:120, 0] = held_mm / 1000.0
    e[182:, 0] = back_mm / 1000.0
    return e


def test_reengage_steps_measure_against_the_held_push_or_zero_after_a_reindex():
    kept = ctx(**ONE_STALL, e_s=_errors(8.0, 8.3))  # in contact, the mapping kept
    result = ReengageSteps(step_mm=1.0, mapping="kept", min_count=1).evaluate(kept)
    assert result.passed and result.value == {"count": 1, "kept": 1, "reindexed": 0,
                                              "max_step_mm": 0.3}
    lost_push = ctx(**ONE_STALL, e_s=_errors(8.0, 0.2))  # kept, but the push is gone
    assert not ReengageSteps(step_mm=1.0).evaluate(lost_push).passed
    reindexed = {"master": START + [(120, "ENGAGED->FADE"), (179, "FADE->ALIGNING"),
                                    (180, "ALIGNING->ENGAGED")], "slave": ONE_STALL["slave"]}
    fine = ReengageSteps(step_mm=1.0).evaluate(ctx(**reindexed, e_s=_errors(8.0, 0.2)))
    assert fine.passed and fine.value["reindexed"] == 1 and fine.value["max_step_mm"] == 0.2
    assert not ReengageSteps(step_mm=1.0, mapping="kept").evaluate(
        ctx(**reindexed, e_s=_errors(8.0, 0.2))).passed
    jump = ReengageSteps(step_mm=1.0).evaluate(ctx(**reindexed, e_s=_errors(8.0, 8.3)))
    assert not jump.passed, "a re-indexed mapping with 8 mm of error is a jump"
    assert not ReengageSteps(min_count=2).evaluate(kept).passed
