"""A short lockstep demo over real processes, recorded by the recorder service into a real
.rrd file, read back through Rerun's own API and CLI."""

from __future__ import annotations

import pytest

from dashboards.readback import load_recording, verify_rrd
from dashboards.recorder import paths
from services.orchestrator import run_cell
from teleop_config.cell import load_config
from teleop_records.summary import build_summary
from tests.support.configs import unique_prefix

pytestmark = pytest.mark.timeout(300)


@pytest.mark.slow
def test_recorder_service_writes_every_tick_and_the_metrics_read_back_equal(tmp_path):
    rrd = tmp_path / "run.rrd"
    config = load_config(overrides={
        "transport.prefix": unique_prefix(),
        "run.max_ticks": 1200,
        "recorder.sinks.rrd_path": str(rrd),
        "recorder.recording_id": "test-recording",
    })
    run = run_cell(config)
    assert run.ok and run.exit_codes["recorder"] == 0
    printed = build_summary(run.records, config, {})["metrics"]
    ok, message = verify_rrd(rrd)
    assert ok, message
    recording = load_recording(rrd)
    rec = recording.records
    assert rec.n == 1200
    per_tick = {p: c for p, c in recording.rows.items()
                if p.startswith(("/records/", "/stats/loops/")) or p in (
                    paths.PHASE, paths.TOOL_SLAVE, paths.TOOL_MASTER, paths.OPERATOR_TARGET)}
    assert len(per_tick) > 20
    assert per_tick == {p: 1200 for p in per_tick}
    assert recording.recording_id == "test-recording" and recording.has_blueprint
    assert rec.equal(run.records) == []
    assert set(recording.loops) == {"master-hw", "master", "slave", "slave-hw"}
    from_file = build_summary(rec, config, {})["metrics"]
    assert from_file == printed


def test_a_cells_recorder_takes_the_orchestrators_relay_of_the_telemetry():
    """Each loop sends every telemetry batch once: to the orchestrator, which relays it to
    the recorder it started (the recording test above runs through that relay). A recorder
    started on its own (``teleop up``) subscribes to the services directly."""
    from services.orchestrator import _service_config
    from teleop_config.cell import load_config

    config = load_config()
    assert config.recorder.telemetry == "direct"
    assert _service_config(config, "tcp/127.0.0.1:7447")["recorder"]["telemetry"] == "relay"
