"""A scenario's cell run in this process: the one-process loop with the fault channels.

``run_in_process(config)`` runs the lockstep cell of ``config`` through
:func:`services.local.run_reference`, whose impaired pose streams cross as the networked
cell carries them (:mod:`services.pose_links`), and returns what the services' run would
(:class:`services.orchestrator.CellRun`): the records, each controller's rejection
counters, every service exiting 0. ``tests/services/test_scenario_library.py`` checks that
the records and the counters equal those of the processes. Process faults and e-stop
presses act on processes and the hardware's latch: a scenario with one is refused
(:class:`~services.scenario.model.ScenarioError`), as is the realtime clock.
"""

from __future__ import annotations

from services.local import run_reference
from services.orchestrator import CellRun
from services.scenario.model import ScenarioError
from teleop_config.faults.estop_entry import EStopEntry
from teleop_config.faults.process import ProcessFault
from teleop_config.names import SERVICES

__all__ = ["in_process_refusal", "run_in_process"]


def in_process_refusal(config) -> str | None:
    """Why ``config``'s run cannot be made in this process, or None."""
    if config.run.clock != "sim":
        return "an in-process run is lockstep only (clock 'sim')"
    for entry in config.impairments:
        if isinstance(entry, ProcessFault | EStopEntry):
            return (f"the timeline's {entry.kind} entry {entry.label!r} needs the service "
                    "processes (run it without --in-process)")
    return None


def run_in_process(config) -> CellRun:
    """The cell run of ``config`` (lockstep, network impairments only) in this process."""
    why = in_process_refusal(config)
    if why is not None:
        raise ScenarioError(why)
    run = run_reference(config)
    finals = {}
    for name in SERVICES:
        counters = run.counters.get(name)
        finals[name] = {
            "rejected": {} if counters is None else counters.snapshot(),
            "resyncs": 0 if counters is None else counters.resyncs,
            "lockstep_timeouts": 0,
        }
    n = run.records.n
    return CellRun(records=run.records, finals=finals, exit_codes=dict.fromkeys(SERVICES, 0),
                   complete=True, wall_s=run.wall_s, progress=dict.fromkeys(SERVICES, n - 1),
                   rows=dict.fromkeys(SERVICES, n))
