"""Record a finished run (records in memory) into a Rerun recording, batch by batch, exactly
as the recorder service does live: scene, configuration, rows, transitions, loop timing and
the Lyapunov value. Used by the recorder process (:mod:`services.procs.recorder_cell`) and by
:func:`services.procs.recorder_reference.record_reference` (the one-process reference run).
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass

import numpy as np

from dashboards.blueprint import teleop_blueprint
from dashboards.recorder.sink import RerunSink
from sim_hw.kraft_urdf import kraft_urdf_path
from teleop_core.metrics import engaged_mask
from teleop_records.records import Records
from teleop_records.sink_config import SinkConfig
from teleop_records.summary import lyapunov_series

__all__ = ["APPLICATION_ID", "RecordStats", "lyapunov_indices", "open_sink", "record_records"]

APPLICATION_ID = "teleop"


@dataclass(frozen=True)
class RecordStats:
    recording_id: str
    rows: int
    gaps: int
    dropped: int
    errors: int


def open_sink(config, sinks: SinkConfig, recording_id: str | None = None) -> RerunSink:
    """A sink for a run of ``config`` (a ``CellConfig``) with the teleop blueprint, the
    scene (both URDFs, environment) and the configuration already logged."""
    sink = RerunSink(
        APPLICATION_ID, recording_id or uuid.uuid4().hex, sinks,
        period_s=1.0 / config.run.rate_hz,
        force_scale=config.control.gains.alpha * config.mapping.scale,
        # without a sink Rerun's recording is disabled and refuses a blueprint (an error
        # with a traceback in the recorder's log)
        blueprint=teleop_blueprint() if sinks.any else None,
    )
    sink.log_scene(kraft_urdf_path(), config.slave_site.urdf_path(),
                   config.slave_site.environment)
    zones = config.control.zones.zone_set("master")
    if zones is not None:
        sink.log_zones(zones)
    sink.log_config(config.model_dump_json())
    return sink


def record_records(
    sink: RerunSink, rec: Records, config=None, *, batch_ticks: int = 1000,
    compute_ns: dict[str, list[int]] | None = None, lyapunov_stride: int = 10,
) -> None:
    """Feed ``rec`` to ``sink`` in batches of ``batch_ticks`` rows, then its transitions,
    the loops' compute times and (with ``config``) L every ``lyapunov_stride`` ticks."""
    for k in range(0, rec.n, batch_ticks):
        rows = {name: arr[k:k + batch_ticks] for name, arr in rec.arrays.items()}
        sink.log_rows(rows, rec.phase[k:k + batch_ticks], int(rec.arrays["tick"][k]))
    for t in rec.transitions:
        sink.log_transition(t.tick, t.side, t.change)
    ticks = rec.arrays["tick"]
    for name, ns in (compute_ns or {}).items():
        sink.log_loop_stats(name, ticks[:len(ns)], compute_ns=ns)
    if config is not None and lyapunov_stride > 0 and rec.n:
        idx = lyapunov_indices(rec, lyapunov_stride)
        if idx.size:
            sink.log_lyapunov(ticks[idx], lyapunov_series(rec, config, idx))


def lyapunov_indices(rec: Records, stride: int = 10) -> np.ndarray:
    """Rows at which L is recorded: every ``stride``-th tick where both sides are engaged
    (before that the coupling is not active, and L of the unaligned arms would dwarf it)."""
    if stride <= 0:
        raise ValueError(f"stride: must be > 0, got {stride}")
    engaged = engaged_mask(rec.arrays)
    idx = np.arange(0, rec.n, stride)
    return idx[engaged[idx]]
