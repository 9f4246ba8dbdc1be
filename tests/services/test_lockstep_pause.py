"""A lockstep cell survives a machine-wide pause (real processes, one router).

Every service of the cell is stopped (SIGSTOP) for longer than the stream filter's
continuity bound (0.5 s of stamps) and continued together, as a loaded machine or a
suspended VM does to them. Each stream then starts a new track and is taken back after its
5th message (a resync); the lockstep loops keep re-sending their last message while they
wait, so that happens within a few re-sends instead of after ``run.lockstep_timeout_s``.
The records still equal the one-process reference bit for bit.

Before the hardware loops re-sent while waiting for the other site, both waited for each
other's confirming messages until the timeout, and every following tick did the same
(tests/system/test_netns.py crawled at one tick per timeout on a loaded CI machine).
"""

from __future__ import annotations

import os
import signal
import time

import pytest

from services.deployment.cells import run_cells
from services.deployment.topology import LOCKSTEP_OVERRIDES
from services.local import run_reference
from teleop_config.cell import load_config
from tests.support.configs import unique_prefix

pytestmark = pytest.mark.timeout(240)

SERVICES = ("master-hw", "master", "slave", "slave-hw")


def _pause_all_at(ticks, pause_s: float, paused: list):
    """A run_cells monitor: stop every service once slave-hw reached each of ``ticks``,
    then continue them all after ``pause_s``."""

    def monitor(procs, collectors):
        pids = [procs[f"cell0/{name}"].popen.pid for name in SERVICES]
        for tick in ticks:
            if not collectors["cell0"].wait_progress("slave-hw", tick, 60):
                return
            for pid in pids:
                os.kill(pid, signal.SIGSTOP)
            time.sleep(pause_s)
            for pid in pids:
                os.kill(pid, signal.SIGCONT)
            paused.append(tick)

    return monitor


@pytest.mark.slow
def test_a_pause_of_the_whole_cell_costs_no_lockstep_timeout():
    cfg = load_config(overrides={
        "transport.prefix": unique_prefix(),
        "transport.json5_overrides": LOCKSTEP_OVERRIDES,
        "run.max_ticks": 2500,
        # Long enough that a run which waits one out cannot pass unnoticed.
        "run.lockstep_timeout_s": 60.0,
    })
    paused: list = []
    ticks = (300, 700, 1100, 1500, 1900)
    run = run_cells(cfg, 1, timeout_s=180, monitor=_pause_all_at(ticks, 1.0, paused))
    cell = run.cells["cell0"]
    assert paused == list(ticks), "the cell ended before it was paused at each tick"
    assert run.finished and cell.ok, {k: v[-8:] for k, v in run.logs.items()}
    timeouts = {name: cell.finals[name]["lockstep_timeouts"] for name in SERVICES}
    assert timeouts == dict.fromkeys(SERVICES, 0), {k: v[-8:] for k, v in run.logs.items()}
    # The pause broke at least one stream's continuity (else it proves nothing) ...
    assert sum(final["resyncs"] for final in cell.finals.values()) >= 1
    # ... and the run is still the reference's, bit for bit.
    reference = run_reference(cfg).records
    assert cell.records.equal(reference) == []
    assert [vars(t) for t in cell.records.transitions] == [
        vars(t) for t in reference.transitions]
