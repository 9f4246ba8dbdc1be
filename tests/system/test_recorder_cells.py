"""One recorder process for several cells: each cell its own Rerun recording (real processes).

Two lockstep cells run through one router (services/deployment/cells.py), and one recorder with
``recorder.cells = ["cell0", "cell1"]`` records both. Each cell's file
(``<dir>/<cell>/<name>.rrd``) is read back (dashboards/readback.py) and holds that cell
only: its recording id ``<recording_id>-<cell>``, its configuration, records and transitions
equal to the one-process reference bit for bit, one row per tick, and the per-tick loop
timing of that cell's own processes (as an independent collector received it), which no
other cell's processes could have produced. The loops of both cells waited for the
recorder's presence in their own cell before tick 0 (their configs record), so every tick
is in the files.

Also: the plan of ids and files, the recorder refusing another cell's batches, a bad
``recorder.cells`` failing at start naming the field, and ``run_cell`` (one cell) refusing
``recorder.cells``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import uuid

import numpy as np
import pytest

from dashboards.readback import load_recording, verify_rrd
from services.deployment.cells import cell_names, run_cells
from services.local import run_reference
from services.orchestrator import run_cell
from services.procs.recorder_cell import LiveRows
from services.procs.recorder_cells import recordings
from services.telemetry import TelemetryBatch
from teleop_config.cell import ConfigError
from tests.support.configs import cell_config

pytestmark = pytest.mark.timeout(300)

TICKS = 800
#: Long enough that a cell waiting it out for a missing recorder token shows in the time.
STARTUP_S = 150.0


def config(**overrides):
    return cell_config(lockstep=True, environ={}, **overrides)


@pytest.mark.slow
def test_one_recorder_writes_each_cell_into_its_own_recording_equal_to_the_reference(
        tmp_path):
    rid = f"cells-{uuid.uuid4().hex[:8]}"
    cfg = config(**{"run.max_ticks": TICKS, "recorder.recording_id": rid,
                    "recorder.sinks.rrd_path": str(tmp_path / "teleop.rrd"),
                    "run.startup_timeout_s": STARTUP_S})
    run = run_cells(cfg, 2, recorder=True)
    assert run.ok and run.recorder_exit == 0 and run.router_exit == 0, {
        k: v[-8:] for k, v in run.logs.items()}
    # Neither cell's loops waited out their startup timeout: the recorder's presence token
    # was there in both cells (without it in cell1, cell1 would start STARTUP_S late).
    assert run.wall_s < STARTUP_S, run.wall_s
    print(f"two cells and their recorder: {run.wall_s:.1f} s")
    reference = run_reference(cfg).records
    names = cell_names(2)
    # One folder per cell, nothing else beside them.
    assert sorted(p.name for p in tmp_path.iterdir()) == names
    recs = {}
    for cell in names:
        path = tmp_path / cell / "teleop.rrd"
        ok, output = verify_rrd(path)
        assert ok, output
        recs[cell] = rec = load_recording(path)
        assert rec.recording_id == f"{rid}-{cell}"
        assert (rec.config().cell, rec.config().transport.cell) == (cell, cell)
        assert rec.records.equal(reference) == [], cell
        assert rec.records.transitions == reference.transitions, cell
        per_tick = {p: n for p, n in rec.rows.items() if p.startswith("/records/")}
        assert per_tick and set(per_tick.values()) == {TICKS}, cell  # no row twice
        assert rec.gaps == [] and rec.rejections == [], cell
        assert run.cells[cell].rejected_total() == 0, cell
    # Nothing of one cell in the other's file: each file's loop timing is its own cell's
    # processes', tick for tick, and differs from the other cell's.
    for cell, other in (names, names[::-1]):
        own, theirs = run.cells[cell].loop_ns, run.cells[other].loop_ns
        recorded = recs[cell].loops
        assert set(recorded) == {"master-hw", "master", "slave", "slave-hw"}
        for service, series in recorded.items():
            ticks, compute_us = series["compute_us"]
            assert np.array_equal(ticks, np.arange(TICKS))
            assert np.array_equal(compute_us, own[service][:, 1].astype(np.float64) / 1e3)
        assert not all(np.array_equal(own[s], theirs[s]) for s in recorded)
    log = "\n".join(run.logs["recorder"])
    for cell in names:
        assert (f"{cell}: recorded {TICKS} of {TICKS} ticks (0 gaps, 0 foreign batches) as "
                f"recording {rid}-{cell} into {tmp_path / cell / 'teleop.rrd'}") in log, log


def test_the_plan_one_id_and_file_per_cell_and_without_cells_the_single_recording():
    cfg = config(**{"recorder.recording_id": "run-42",
                    "recorder.sinks.rrd_path": "/recordings/teleop.rrd",
                    "recorder.cells": ["cell0", "cell1"]})
    plans = recordings(cfg)
    assert [(p.cell, p.config.cell, p.config.transport.cell, p.recording_id,
             p.sinks.rrd_path) for p in plans] == [
        ("cell0", "cell0", "cell0", "run-42-cell0", "/recordings/cell0/teleop.rrd"),
        ("cell1", "cell1", "cell1", "run-42-cell1", "/recordings/cell1/teleop.rrd")]
    assert plans[1].config.model_dump(exclude={"cell", "transport"}) == \
        cfg.model_dump(exclude={"cell", "transport"})
    single = config(**{"recorder.recording_id": "run-42", "cell": "cell3",
                       "recorder.sinks.rrd_path": "/recordings/teleop.rrd"})
    [plan] = recordings(single)
    assert (plan.cell, plan.recording_id, plan.sinks.rrd_path) == (
        "cell3", "run-42", "/recordings/teleop.rrd")
    # Without a recording id, the cells' ids share one drawn for the run.
    drawn = [p.recording_id for p in recordings(config(**{"recorder.cells": ["a", "b"]}))]
    assert drawn[0].removesuffix("-a") == drawn[1].removesuffix("-b")


def test_the_recorder_drops_another_cells_batches():
    live = LiveRows(config(**{"run.max_ticks": 10}), sink=None)
    arrays = {"q_s": np.zeros((1, 7)), "qd_s": np.zeros((1, 7)), "wrench_s": np.zeros((1, 6)),
              "loop_ns": np.zeros((1, 2), dtype=np.int64)}
    live(TelemetryBatch("slave-hw", 0, arrays, sender_id="cell1/slave-hw").encode())
    live(TelemetryBatch("slave-hw", 0, arrays, sender_id="cell0/slave").encode())  # undecodable
    assert (live.foreign, live.bad) == (1, 1) and not live.asm.filled["slave-hw"].any()
    live(TelemetryBatch("slave-hw", 0, arrays, sender_id="cell0/slave-hw").encode())
    assert live.foreign == 1 and live.asm.filled["slave-hw"][0]


@pytest.mark.parametrize(("cells", "message"), [
    ('["cell0", "cell/1"]', "recorder.cells: must not contain '/'"),
    ('["cell0", "cell0"]', "recorder.cells: 'cell0' is listed twice"),
    ('["c*"]', "recorder.cells: 'c*' has an empty chunk"),
])
@pytest.mark.slow
def test_a_bad_recorder_cells_fails_at_start_naming_the_field(cells, message):
    env = {**os.environ, "TELEOP__RECORDER__CELLS": cells}
    done = subprocess.run([sys.executable, "-m", "services.run", "recorder"], env=env,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and message in done.stderr, done.stderr


def test_several_cells_refuse_the_web_viewer_sink():
    with pytest.raises(ConfigError, match=r"recorder\.cells: the web viewer sink"):
        config(**{"recorder.cells": ["cell0", "cell1"], "recorder.sinks.web": True})


def test_a_run_of_one_cell_refuses_recorder_cells():
    cfg = config(**{"recorder.cells": ["cell0", "cell1"], "run.max_ticks": 10})
    with pytest.raises(ConfigError, match=r"recorder\.cells: \['cell0', 'cell1'\]: this "
                                          r"command runs one cell"):
        run_cell(cfg)
