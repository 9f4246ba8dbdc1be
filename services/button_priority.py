"""``teleop estop`` runs above the cell's loops from its first instruction.

Beside a realtime cell that holds its CPUs (SCHED_FIFO loops at ``run.realtime_priority``,
50 by default), a process at normal priority gets a few percent of them: the button's own
start-up (importing the command line) then took over 10 s on the 2-core machine before it
sent anything. So the ``teleop`` entry point asks for SCHED_FIFO at ``BUTTON_PRIORITY``
before any other import when its command is ``estop`` (standard library only here); the
command raises it to ``run.realtime_priority`` + 2 once the config is read, if that is
higher. Where the privilege is missing this changes nothing.
"""

from __future__ import annotations

import os

__all__ = ["BUTTON_PRIORITY", "raise_for_the_button"]

#: Above the default loops (hardware 50, controllers 49) and their Zenoh threads (51).
BUTTON_PRIORITY = 60


def raise_for_the_button(argv: list[str]) -> bool:
    """SCHED_FIFO at :data:`BUTTON_PRIORITY` if ``argv`` runs ``teleop estop``."""
    if "estop" not in argv[1:2]:
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(BUTTON_PRIORITY))
    except (AttributeError, OSError):
        return False  # the command warns once its logging is set up
    return True
