"""``teleop status``: the live view of a running cell.

The board's arithmetic on synthetic batches (rate, misses, CPU, state names, the window),
and the command itself attached to a running cell of real processes, as a user runs it.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from services.orchestrator import run_cell
from services.status import StatusBoard
from services.telemetry import LOOP_FIELD, TelemetryBatch
from teleop_config.cell import load_config
from teleop_core.safety.states import SafetyState
from tests.support.configs import unique_prefix

SERVICES = ("master", "master-hw", "slave", "slave-hw")


def _batch(start: int, n: int, period_ns, cpu_s: float, state=SafetyState.ENGAGED, age=2,
           service="master"):
    loop = np.zeros((n, 2), dtype=np.int64)
    loop[:, 0] = period_ns
    arrays = {LOOP_FIELD: loop, "state_m": np.full(n, int(state), dtype=np.int8),
              "age_m": np.full(n, age, dtype=np.int64)}
    return TelemetryBatch(service, start, arrays,
                          live={"cpu_s": cpu_s, "rejected": 3, "resyncs": 1,
                                "lockstep_timeouts": 0})


def test_rate_misses_cpu_and_state_over_the_window():
    board = StatusBoard(period_s=0.001, window_s=2.0)
    periods = np.full(10, 1_000_000)
    periods[:2] = 2_000_000  # two of every ten ticks late (> 1.5 periods)
    for k in range(20):  # ten ticks every 10 ms of arrivals: 1 kHz; 0.25 core
        board.add(_batch(10 * k, 10, periods, cpu_s=0.0025 * k), now=100.0 + 0.01 * k)
    (row,) = board.rows(now=100.3)
    assert row.tick == 199 and row.rate_hz == pytest.approx(1000.0)
    assert row.misses_pct == pytest.approx(20.0)
    assert row.cpu_pct == pytest.approx(25.0)
    assert (row.state, row.peer_age_ticks, row.rejected, row.resyncs) == ("ENGAGED", 2, 3, 1)
    assert row.last_seen_s == pytest.approx(0.11)


def test_old_arrivals_leave_the_window_and_lockstep_has_no_misses():
    board = StatusBoard(period_s=None, window_s=1.0)
    board.add(_batch(0, 10, 1_000_000, cpu_s=0.0), now=0.0)
    board.add(_batch(10, 10, 1_000_000, cpu_s=1.0), now=1.0)  # a slow start: 10 Hz
    for k in range(2, 12):  # then 1000 ticks/s
        board.add(_batch(10 * k, 10, 1_000_000, cpu_s=1.0, state=SafetyState.HOLD),
                  now=1.0 + 0.01 * (k - 1))
    (row,) = board.rows(now=1.2)
    assert row.rate_hz == pytest.approx(1000.0, rel=0.2)
    assert row.misses_pct is None and row.state == "HOLD"


def test_undecodable_payloads_are_counted_not_shown():
    board = StatusBoard(period_s=0.001)
    board.add_payload(b"TLM2garbage")
    assert board.rejected_batches == 1 and board.rows() == []


@pytest.mark.timeout(300)
@pytest.mark.slow
def test_status_attached_to_a_running_cell_shows_every_service():
    config = load_config(overrides={"transport.prefix": unique_prefix(),
                                    "run.max_ticks": 4000})
    seen: list = []

    def control(procs, run):
        if not run.wait_progress("slave", 300, 120):
            return
        done = subprocess.run(
            [sys.executable, "-m", "services.cli", "status", "--connect", run.hub,
             "--prefix", config.transport.prefix, "--cell", config.cell, "--json",
             "--seconds", "1.5"], capture_output=True, text=True, timeout=60)
        seen.append(done)

    run = run_cell(config, control=control)
    assert run.ok
    assert seen, "the cell ended before the status could attach"
    done = seen[0]
    assert done.returncode == 0, done.stdout + done.stderr
    snapshot = json.loads(done.stdout.strip().splitlines()[-1])
    rows = {r["service"]: r for r in snapshot["services"]}
    assert set(rows) == set(SERVICES)
    for name, row in rows.items():
        assert 300 <= row["tick"] < 4000, name
        assert row["rate_hz"] > 0 and row["cpu_pct"] > 0, name
        assert row["rejected"] == 0 and row["lockstep_timeouts"] == 0, name
        assert row["misses_pct"] is None, name  # lockstep: no deadlines
    assert rows["master"]["state"] in {s.name for s in SafetyState}
    assert rows["slave"]["state"] in {s.name for s in SafetyState}
    assert rows["master-hw"]["state"] is None


@pytest.mark.slow
def test_status_with_no_cell_says_so_and_fails():
    done = subprocess.run(
        [sys.executable, "-m", "services.cli", "status", "--prefix",
         unique_prefix(), "--seconds", "0.5"],
        capture_output=True, text=True, timeout=60)
    assert done.returncode == 1
    assert "no telemetry from cell 'cell0'" in done.stdout + done.stderr
