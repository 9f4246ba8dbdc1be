"""The ``recorder`` service: every telemetry stream of one or several cells, over Zenoh, into
Rerun.

It is the only process that imports rerun. It records its config's own cell, or each cell
of ``recorder.cells`` (one process, one Zenoh session, one Rerun recording per cell: its own
recording id ``<recording_id>-<cell>`` and its own file ``<dir>/<cell>/<name>.rrd``, see
:mod:`services.procs.recorder_cells`). For each cell (:class:`~services.procs.recorder_cell.
CellRecorder`) it subscribes to ``<cell>/<side>/telemetry/*``, assembles the services' parts
of each tick into full rows, and logs every tick that all four services have reported, in
order, in batches (``send_columns``); transitions, rejection counters, loop statistics and L
(after the run) follow. A control loop never waits for it: telemetry is published with
congestion control DROP; a batch that never arrives shows up as a counted gap in the
recording (``RerunSink.gaps``).

Each cell's recording is closed as soon as that cell is done (its four final reports, or
its four services seen and gone), so a cell that ends early has its complete file while
the others go on; the process exits when every cell's recording is closed, or on
SIGINT/SIGTERM (each open recording then gets what arrived, and its footer).
"""

from __future__ import annotations

import logging
import time

from services.procs.realtime import step_aside
from services.procs.recorder_cell import FINAL_WAIT_S, CellRecorder
from services.procs.recorder_cells import recordings
from services.procs.runtime import ServiceRuntime

__all__ = ["main"]

log = logging.getLogger(__name__)

#: How often the recorder looks at its cells (logs complete rows, checks presence).
POLL_S = 0.05


def main(config, name: str = "recorder") -> int:
    if config.run.clock == "realtime":
        step_aside(config.run)
    plans = recordings(config)
    rt = ServiceRuntime(config, name)
    rt.install_signal_handlers()
    cells: list[CellRecorder] = []
    try:
        for plan in plans:  # every cell subscribed and present before any recording opens
            cells.append(CellRecorder(rt, plan))
        for cell in cells:
            cell.open()
        if len(cells) > 1:
            log.info("recording %d cells: %s", len(cells),
                     ", ".join(f"{c.cell} as {c.plan.recording_id}" for c in cells))
        while not rt.stop.is_set() and not all(c.closed for c in cells):
            now = time.monotonic()
            for cell in cells:
                cell.poll(now)
            time.sleep(POLL_S)
        if not all(c.closed for c in cells):
            time.sleep(FINAL_WAIT_S)  # stopped: the last batches of the other services
    finally:
        for cell in cells:
            cell.close()
        rt.close({c.cell: c.stats() for c in cells})
    return 0
