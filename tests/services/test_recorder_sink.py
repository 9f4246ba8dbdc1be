"""RerunSink on synthetic rows: gap counting, bad input, the bounded queue, events, and the
web sink served on loopback."""

from __future__ import annotations

import socket
import threading
import urllib.request

import numpy as np
import pytest
from rerun.chunk import RrdReader

from dashboards.readback import load_recording
from dashboards.recorder import paths
from dashboards.recorder.sink import RerunSink
from dashboards.recorder.sinks import SinkProcesses
from services.transport.ports import free_port
from teleop_core.safety.states import SafetyState
from teleop_records.records import Records
from teleop_records.sink_config import SinkConfig


def _rows(start: int, n: int) -> tuple[dict[str, np.ndarray], np.ndarray]:
    rec = Records(n, 6, 7)
    rec.arrays["tick"][:] = np.arange(start, start + n)
    rec.arrays["x_s"][:, 0] = np.arange(n) * 1e-3
    rec.arrays["eps_m"][:, 3] = rec.arrays["eps_s"][:, 3] = 1.0
    rec.phase[:] = "free"
    return rec.arrays, rec.phase


def _sink(tmp_path, **kw) -> RerunSink:
    return RerunSink("teleop-test", "gaps", SinkConfig(rrd_path=str(tmp_path / "g.rrd")), **kw)


def test_gaps_between_and_inside_batches_are_counted_and_logged(tmp_path):
    sink = _sink(tmp_path)
    sink.log_rows(*_rows(0, 100), 0)
    sink.log_rows(*_rows(150, 50), 150)  # ticks 100..149 missing
    arrays, phase = _rows(200, 10)
    arrays = {k: np.delete(v, [3, 4], axis=0) for k, v in arrays.items()}  # 203, 204 missing
    sink.log_rows(arrays, np.delete(phase, [3, 4]), 200)
    sink.close()
    assert (sink.gaps, sink.missing_ticks, sink.rows_logged) == (2, 52, 158)
    recording = load_recording(tmp_path / "g.rrd")
    assert recording.gaps == [(150, 50), (205, 2)]
    assert recording.records.n == 158
    assert recording.rows["/records/x_s"] == 158
    np.testing.assert_array_equal(recording.records["tick"][98:101], [98, 99, 150])


def test_rows_going_back_are_counted_as_out_of_order_not_as_gaps(tmp_path):
    sink = RerunSink("teleop-test", "ooo", SinkConfig(), threaded=False)
    sink.log_rows(*_rows(0, 20), 0)
    sink.log_rows(*_rows(10, 5), 10)
    sink.close()
    assert (sink.gaps, sink.out_of_order) == (0, 1)


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda a, p: (dict(a, x_s=a["x_s"][:-1]), p), "x_s"),
        (lambda a, p: (a, p[:-1]), "x_s|tick|phase|rows"),
        (lambda a, p: (dict(a, tick=a["tick"][::-1].copy()), p), "start_tick|tick"),
    ],
)
def test_bad_rows_raise_value_error_naming_the_argument(mutate, message):
    sink = RerunSink("teleop-test", "bad", SinkConfig(), threaded=False)
    arrays, phase = mutate(*_rows(0, 10))
    with pytest.raises(ValueError, match=message):
        sink.log_rows(arrays, phase, 0)
    assert sink.gaps == 0
    sink.close()


def test_full_queue_drops_and_counts_instead_of_blocking():
    sink = RerunSink("teleop-test", "full", SinkConfig(), queue_size=1)
    sink.flush()  # the constructor's own items are done
    release, busy = threading.Event(), threading.Event()

    def hold():
        busy.set()
        release.wait(30)

    assert sink._submit(hold)
    busy.wait(30)  # the worker is inside hold(): the queue is empty, one slot
    assert sink.log_rows(*_rows(0, 5), 0) is True
    assert sink.log_rows(*_rows(5, 5), 5) is False
    assert sink.dropped == 1
    release.set()
    sink.close()
    assert sink.rows_logged == 5 and sink.errors == 0


def test_transitions_rejections_and_loop_stats_round_trip(tmp_path):
    sink = _sink(tmp_path)
    sink.log_rows(*_rows(0, 30), 0)
    sink.log_transition(7, "master", "ENGAGED->FADE")
    sink.log_transition(7, "slave", "ENGAGED->HOLD")
    sink.log_rejection(12, "slave", "stale", 3)
    sink.log_loop_stats("master", np.arange(30), period_ns=np.full(30, 1_000_000),
                        compute_ns=np.arange(30) * 1000)
    sink.log_lyapunov([0, 10, 20], [3.0, 2.0, 1.0])
    with pytest.raises(ValueError, match="compute_ns"):
        sink.log_loop_stats("master", np.arange(30), compute_ns=np.arange(29))
    sink.close()
    r = load_recording(tmp_path / "g.rrd")
    assert [(t.tick, t.side, t.change) for t in r.records.transitions] == [
        (7, "master", "ENGAGED->FADE"), (7, "slave", "ENGAGED->HOLD")]
    assert [(x["tick"], x["service"], x["reason"], x["count"]) for x in r.rejections] == [
        (12, "slave", "stale", 3)]
    np.testing.assert_array_equal(r.loops["master"]["period_us"][1], np.full(30, 1000.0))
    np.testing.assert_array_equal(r.loops["master"]["compute_us"][1], np.arange(30.0))
    np.testing.assert_array_equal(r.lyapunov[1], [3.0, 2.0, 1.0])
    names = _series_names(tmp_path / "g.rrd")
    assert names[paths.rejection_path("slave", "stale")] == ["slave: stale (messages)"]
    assert names[paths.loop_path("master", "period_us")] == ["master period (µs)"]


def _series_names(rrd) -> dict[str, list[str]]:
    out = {}
    for chunk in RrdReader(rrd).stream().collect().stream():
        batch = chunk.to_record_batch()
        if chunk.is_static and "SeriesLines:names" in batch.schema.names:
            out[chunk.entity_path] = batch.column("SeriesLines:names").to_pylist()[0]
    return out


def test_error_plots_skip_ticks_that_are_not_engaged(tmp_path):
    arrays, phase = _rows(0, 20)
    arrays["state_m"][:] = arrays["state_s"][:] = int(SafetyState.ENGAGED)
    arrays["gain_m"][:] = arrays["gain_s"][:] = 1.0
    arrays["gain_s"][:5] = 0.5  # ramping in: not engaged at full gain
    sink = _sink(tmp_path, threaded=False)
    sink.log_rows(arrays, phase, 0)
    sink.close()
    rows = load_recording(tmp_path / "g.rrd").rows
    assert rows[paths.POSITION_ERROR] == rows[paths.ORIENTATION_ANGLE] == 15
    assert rows[paths.FORCE_NORMS] == 20


def test_web_sink_serves_the_bundled_viewer_on_loopback():
    config = SinkConfig(web=True, web_port=free_port(), web_grpc_port=free_port())
    sink = RerunSink("teleop-test", "web", config)
    try:
        assert sink._procs.web_served
        with urllib.request.urlopen(f"http://127.0.0.1:{config.web_port}/", timeout=10) as r:
            page = r.read().decode()
        assert r.status == 200 and "re_viewer" in page
        sink.log_rows(*_rows(0, 10), 0)
        sink.flush()
    finally:
        web = sink._procs.web
        sink.close()
    assert web.poll() is not None and sink._procs.web is None  # the server itself ended
    with pytest.raises(ConnectionRefusedError):
        socket.create_connection(("127.0.0.1", config.web_port), timeout=5)


def test_web_server_that_cannot_start_is_reported():
    procs = SinkProcesses()
    bad = SinkConfig(web=True, bind="256.0.0.1")
    with pytest.raises(RuntimeError, match="serve-web"):
        procs.start_web(bad, ready_timeout_s=20)
    assert procs.web is None


def test_vectorised_joint_transforms_match_rerun_compute_transform():
    import rerun as rr

    from dashboards.recorder.columns import joint_quaternions
    from dashboards.recorder.scene import JointSpec
    from sim_hw.kraft_urdf import kraft_urdf_path
    from sim_hw.slave_site import SlaveSiteConfig

    q = np.linspace(-2.5, 2.5, 11)
    for urdf, prefix in ((kraft_urdf_path(), "master/"), (SlaveSiteConfig().urdf_path(), "s/")):
        tree = rr.urdf.UrdfTree.from_file_path(urdf, frame_prefix=prefix)
        for joint in (j for j in tree.joints() if j.joint_type == "revolute"):
            spec = JointSpec.of(joint)
            assert spec.parent_frame.startswith(prefix) and spec.child_frame.startswith(prefix)
            ref = np.array([joint.compute_transform(float(x), clamp=False)
                            .quaternion.as_arrow_array().to_pylist()[0] for x in q])
            mine = joint_quaternions(spec, q)
            sign = np.sign(np.sum(mine * ref, axis=1))[:, None]  # q and -q are one rotation
            np.testing.assert_allclose(mine, sign * ref, atol=2e-7)


def test_recording_without_a_record_field_is_refused_by_name(tmp_path):
    sink = _sink(tmp_path)
    arrays, phase = _rows(0, 5)
    sink.log_rows({k: v for k, v in arrays.items() if k != "q_s"}, phase, 0)
    sink.close()
    with pytest.raises(ValueError, match="/records/q_s"):
        load_recording(tmp_path / "g.rrd")
