"""The ``estop`` timeline entry: the operator presses the emergency stop, and clears it.

::

    [[timeline]]
    kind = "estop"
    name = "stop"
    start_tick = 3500     # the press (or start_s)
    end_tick = 5000       # the clear (or end_s); omitted: never cleared

The entry is the stop button wired to both hardware services: each acts on it at the
exact tick, as it acts on a press that arrives on ``operator/estop``
(services/procs/estop.py), so a lockstep run with an e-stop stays deterministic. The clear
is refused, as a clear from ``teleop estop --clear`` is, unless both arms are at rest then.
Assertions name the entry as an event: its interval is [press, clear).
"""

from __future__ import annotations

from typing import Literal

from teleop_config.faults.timing import Timed

__all__ = ["EStopEntry"]


class EStopEntry(Timed):
    """A press at the interval's start; a clear at its end (if it has one)."""

    kind: Literal["estop"] = "estop"

    def applies_to(self, stream: str, receiver: str) -> bool:
        """No stream carries it: the hardware services read it from the timeline."""
        return False
