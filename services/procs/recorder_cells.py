"""Which cells one recorder records, and each cell's recording id, file and configuration.

A recorder records the cells of ``recorder.cells``, or, when that is empty, its config's own
``cell`` alone (one recording, with ``recorder.recording_id`` and ``recorder.sinks`` as given:
what a single-cell recorder always did). With ``recorder.cells`` each cell gets a Rerun
recording of its own:

* **recording id** ``<recording_id>-<cell>``. Every process of a run has the same
  ``recorder.recording_id`` (compose: ``TELEOP_RECORDING_ID``), so every process of cell C
  names C's recording alike, and no two cells share an id (the viewer would merge them);
  without a ``recording_id`` the recorder draws one at random for the run and derives the
  cells' ids from it;
* **file** ``<dir>/<cell>/<name>`` for ``recorder.sinks.rrd_path = <dir>/<name>``: one folder
  per cell, so that ``teleop report <dir>/<cell>`` finds the cell's one .rrd and writes its
  report beside it (``<dir>/<cell>/report/``) without meeting another cell's;
* **configuration** the recorder's own with the cell's name (:func:`cell_config`): the run of
  every recorded cell is the recorder's run (motion, rate, ticks), as in
  ``services.deployment.cells`` where the cells differ only in their names. That configuration is
  what the cell's recording stores under ``/run/config``, so the report of one file is the
  report of its cell.

Rerun-free: the plan is made before any stream is opened.
"""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from pathlib import PurePath

from teleop_config.cell import CellConfig, with_updates

__all__ = ["CellRecording", "cell_config", "cell_recording_id", "cell_rrd_path",
           "other_cells_problem", "recorded_cells", "recordings"]


def recorded_cells(config: CellConfig) -> list[str]:
    """``recorder.cells``, or ``[config.cell]`` when that is empty."""
    return list(config.recorder.cells) or [config.cell]


def other_cells_problem(config: CellConfig) -> str | None:
    """Why a command that runs ``config``'s one cell (``run_cell``: ``teleop demo``, ``up``,
    ``scenario``) cannot take ``recorder.cells``, or None: its recorder would wait for cells
    that nobody runs, and it records its own cell as given without it."""
    if not config.recorder.cells:
        return None
    return (f"recorder.cells: {list(config.recorder.cells)}: this command runs one cell "
            f"({config.cell!r}) and records it without recorder.cells; record several cells "
            "with `teleop run recorder` beside their services (docs/recording.md)")


def cell_recording_id(recording_id: str, cell: str) -> str:
    """The recording id of ``cell`` in a recording of several cells."""
    return f"{recording_id}-{cell}"


def cell_rrd_path(rrd_path: str | None, cell: str) -> str | None:
    """``<dir>/<cell>/<name>`` for ``rrd_path = <dir>/<name>`` (None stays None)."""
    if rrd_path is None:
        return None
    path = PurePath(rrd_path)
    return str(path.parent / cell / path.name)


def cell_config(config: CellConfig, cell: str) -> CellConfig:
    """``config`` for ``cell``: its name in ``cell`` and ``transport.cell`` (validated)."""
    if config.cell == cell:
        return config
    transport = with_updates(config.transport, cell=cell)
    return with_updates(config, cell=cell, transport=transport)


@dataclass(frozen=True)
class CellRecording:
    """One recording a recorder writes: the cell, its config, recording id and sinks."""

    cell: str
    config: CellConfig
    recording_id: str
    #: ``recorder.sinks`` with the cell's file (``rrd_path``).
    sinks: object


def recordings(config: CellConfig) -> list[CellRecording]:
    """The recordings ``config``'s recorder writes, one per recorded cell (module doc)."""
    sinks = config.recorder.sinks
    if not config.recorder.cells:
        return [CellRecording(config.cell, config,
                              config.recorder.recording_id or uuid.uuid4().hex, sinks)]
    base = config.recorder.recording_id or uuid.uuid4().hex
    out = []
    for cell in config.recorder.cells:
        cell_sinks = with_updates(sinks, rrd_path=cell_rrd_path(sinks.rrd_path, cell))
        out.append(CellRecording(cell, cell_config(config, cell),
                                 cell_recording_id(base, cell), cell_sinks))
    return out
