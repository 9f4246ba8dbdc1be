"""Run the one-process reference loop and record it into an ``.rrd`` file, batch by batch as
the recorder process does live (:func:`dashboards.record.record_records`): the recording of
a run that has none, for tests and for the report of a reference run.

With the recorder process (:mod:`services.procs.recorder`, :mod:`~services.procs.
recorder_cell`) this is where ``services`` calls into ``dashboards`` (docs/architecture.md,
"Layers").
"""

from __future__ import annotations

from pathlib import Path

from dashboards.record import RecordStats, open_sink, record_records
from services.local import run_reference
from teleop_records.sink_config import SinkConfig

__all__ = ["record_reference"]


def record_reference(
    config, rrd_path: str | Path, *, recording_id: str | None = None, batch_ticks: int = 1000,
):
    """Run the one-process reference loop of ``config`` and record it into ``rrd_path``.
    Returns ``(ReferenceRun, RecordStats)``."""
    run = run_reference(config)
    sink = open_sink(config, SinkConfig(rrd_path=str(rrd_path)), recording_id)
    try:
        record_records(sink, run.records, config, batch_ticks=batch_ticks,
                       compute_ns=run.compute_ns)
    finally:
        sink.close()
    stats = RecordStats(sink.rec.get_recording_id() or "", sink.rows_logged, sink.gaps,
                        sink.dropped, sink.errors)
    return run, stats
