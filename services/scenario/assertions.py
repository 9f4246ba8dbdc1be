"""The assertion vocabulary of scenario files (``[[assert]]``, told apart by ``kind``).

Every assertion evaluates to an :class:`AssertionResult` ``(name, passed, value, bound)``;
see :mod:`services.scenario.assert_base` for ``known_failure`` and windows, and the
``checks_*`` modules for each kind. docs/faults.md lists them all.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from services.scenario.assert_base import AssertionResult, Window
from services.scenario.checks_estop import EStopLatched
from services.scenario.checks_recovery import RecoversWithin, ReengageSteps, TransitionCount
from services.scenario.checks_run import ProcessesOk, RecordsComplete, RejectionsMatch
from services.scenario.checks_safety import (
    AllFinite,
    EngageSteps,
    FadeWithin,
    HoldWithin,
    ReengagedWithin,
    StateAtEnd,
    TorqueWithinLimits,
    Transitions,
)
from services.scenario.checks_values import Metric, Signal
from services.scenario.checks_zones import VirtualWall

__all__ = ["Assertion", "AssertionResult", "Window"]

Assertion = Annotated[
    HoldWithin | FadeWithin | ReengagedWithin | EngageSteps | TorqueWithinLimits | AllFinite
    | Signal | Metric | StateAtEnd | Transitions | RejectionsMatch | RecordsComplete | ProcessesOk
    | VirtualWall | TransitionCount | RecoversWithin | ReengageSteps | EStopLatched,
    Field(discriminator="kind"),
]
