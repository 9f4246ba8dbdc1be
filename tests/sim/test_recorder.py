"""RerunSink: a short reference run recorded into a real .rrd and read back.

One 1500-tick run of the demo motion is recorded once per module (about 3 s); the tests
check the file with ``rerun rrd verify``, the row count of every per-tick stream, the
bit-for-bit round trip of the records and that the metrics from the file equal those from
memory.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from rerun.chunk import RrdReader

from dashboards.readback import load_recording, verify_rrd
from dashboards.record import APPLICATION_ID
from dashboards.recorder import paths
from services.procs.recorder_reference import record_reference
from teleop_config.cell import load_config
from teleop_core.metrics import compute_metrics, engaged_mask
from teleop_records.summary import build_summary, metrics_context

TICKS = 1500


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    config = load_config(overrides={"run.motion": "demo", "run.max_ticks": TICKS})
    path = tmp_path_factory.mktemp("rec") / "run.rrd"
    run, stats = record_reference(config, path, recording_id="test-run", batch_ticks=400)
    return config, run, stats, path, load_recording(path)


def test_rrd_verify_passes(recorded):
    _, _, _, path, _ = recorded
    ok, output = verify_rrd(path)
    assert ok, output


def test_sink_logged_every_row_without_loss(recorded):
    _, run, stats, _, _ = recorded
    assert (stats.rows, stats.gaps, stats.dropped, stats.errors) == (run.records.n, 0, 0, 0)


def test_every_per_tick_stream_has_one_row_per_tick(recorded):
    _, run, _, _, recording = recorded
    per_tick = [
        p for field in run.records.arrays if field != "tick"
        for p, _, _ in paths.field_entity(field)
    ]
    per_tick += [paths.PHASE, paths.TOOL_SLAVE, paths.TOOL_MASTER, paths.OPERATOR_TARGET,
                 paths.FORCE_NORMS]
    per_tick += [paths.joint_path("master", f"kraft_joint_{i}") for i in range(1, 7)]
    per_tick += [paths.joint_path("slave", f"lbr_iiwa_joint_{i}") for i in range(1, 8)]
    counts = {p: recording.rows.get(p, 0) for p in per_tick}
    assert counts == {p: TICKS for p in per_tick}


def test_error_plots_have_exactly_the_engaged_ticks(recorded):
    _, run, _, _, recording = recorded
    engaged = int(engaged_mask(run.records.arrays).sum())
    assert 0 < engaged < TICKS  # the run starts disengaged (INIT, ALIGNING)
    for path in (paths.POSITION_ERROR, paths.ORIENTATION_ERROR, paths.ORIENTATION_ANGLE):
        assert recording.rows[path] == engaged, path


def test_every_plotted_series_is_named_with_a_colour(recorded):
    _, _, _, path, _ = recorded
    store = RrdReader(path).stream().collect()
    named = {}
    for chunk in store.stream():
        if chunk.is_static:
            batch = chunk.to_record_batch()
            if "SeriesLines:names" in batch.schema.names:
                names = batch.column("SeriesLines:names").to_pylist()[0]
                colours = batch.column("SeriesLines:colors").to_pylist()[0]
                named[chunk.entity_path] = (names, colours)
    scalars = [p for p, n in _scalar_widths(store).items() if n]
    assert len(scalars) > 30
    for entity in scalars:
        assert entity in named, f"{entity}: plotted without series names"
        names, colours = named[entity]
        assert len(names) == len(colours) == _scalar_widths(store)[entity], entity
        assert len(set(names)) == len(names), entity
    assert named[paths.loop_path("slave", "compute_us")][0] == ["slave compute (µs)"]


def _scalar_widths(store) -> dict[str, int]:
    out = {}
    for chunk in store.stream():
        batch = chunk.to_record_batch()
        if not chunk.is_static and "Scalars:scalars" in batch.schema.names:
            out[chunk.entity_path] = len(batch.column("Scalars:scalars").to_pylist()[0])
    return out


def test_records_come_back_bit_for_bit(recorded):
    _, run, _, _, recording = recorded
    assert recording.records.n == run.records.n
    assert run.records.equal(recording.records) == []
    assert recording.records.transitions == run.records.transitions
    assert all(recording.records[name].dtype == arr.dtype
               for name, arr in run.records.arrays.items())


def test_metrics_from_recording_equal_metrics_in_memory(recorded):
    config, run, _, _, recording = recorded
    assert recording.config() == config
    ctx = metrics_context(config)
    from_memory = compute_metrics(run.records.arrays, run.records.phase, ctx)
    from_file = compute_metrics(recording.records.arrays, recording.records.phase, ctx)
    assert from_file == from_memory
    assert from_memory["position_rms_mm"] is not None
    summary_file = build_summary(recording.records, recording.config(), {})
    assert summary_file["metrics"] == build_summary(run.records, config, {})["metrics"]


def test_blueprint_and_ids_are_in_the_recording(recorded):
    _, _, _, path, recording = recorded
    reader = RrdReader(path)
    assert [b.application_id for b in reader.blueprints()] == [APPLICATION_ID]
    assert (recording.application_id, recording.recording_id) == (APPLICATION_ID, "test-run")
    assert recording.has_blueprint


def test_loop_timing_and_lyapunov_are_recorded(recorded):
    _, run, _, _, recording = recorded
    ticks, compute_us = recording.loops["slave"]["compute_us"]
    np.testing.assert_array_equal(ticks, np.arange(TICKS))
    np.testing.assert_allclose(compute_us * 1e3, run.compute_ns["slave"], rtol=1e-12)
    lticks, values = recording.lyapunov
    every_10th = np.arange(0, TICKS, 10)
    np.testing.assert_array_equal(lticks, every_10th[engaged_mask(run.records.arrays)[
        every_10th]])  # L only where the coupling is active
    assert lticks[0] > 0
    assert np.all(np.isfinite(values)) and np.all(values >= 0.0)


def test_static_scene_holds_both_arms_and_the_environment(recorded):
    _, _, _, path, _ = recorded
    store = RrdReader(path).stream().collect()
    static = {c.entity_path for c in store.stream() if c.is_static}
    assert {paths.MASTER_MOUNT, paths.SLAVE_MOUNT, paths.MASTER_TF_STATIC,
            paths.SLAVE_TF_STATIC, f"{paths.ENVIRONMENT}/table",
            f"{paths.ENVIRONMENT}/wall", paths.CONFIG} <= static
    assert any(p.startswith("/slave/lbr_iiwa/visual_geometries/") for p in static)
    assert any(p.startswith("/master/kraft_master/visual_geometries/") for p in static)


def test_a_recording_from_before_the_motion_rename_reads_back(recorded):
    """Recordings written while the field was ``run.scenario`` keep their config."""
    config, _, _, _, recording = recorded
    old = json.loads(recording.config_json)
    old["run"]["scenario"] = old["run"].pop("motion")
    assert replace(recording, config_json=json.dumps(old)).config() == config
