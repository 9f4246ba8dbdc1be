"""Dashboards: the blueprint's views point at recorded entities, the report writes real
PNGs and pages from the recording alone, replay serves the file on loopback, CLI commands."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import urllib.request

import pytest
import typer
from typer.testing import CliRunner

from dashboards.blueprint import teleop_blueprint
from dashboards.cli import register
from dashboards.readback import load_recording
from dashboards.report import find_rrd, replay, report
from services.procs.recorder_reference import record_reference
from services.transport.ports import free_port
from teleop_config.cell import load_config
from teleop_records.summary import build_summary

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    config = load_config(overrides={"run.motion": "demo", "run.max_ticks": 1200})
    out = tmp_path_factory.mktemp("run")
    run, _ = record_reference(config, out / "recording.rrd")
    return config, run, out


def _views(container):
    for item in container.contents:
        if hasattr(item, "origin"):
            yield item
        else:
            yield from _views(item)


def test_every_view_of_the_blueprint_shows_recorded_entities(run_dir):
    _, _, out = run_dir
    recording = load_recording(out / "recording.rrd")
    views = list(_views(teleop_blueprint().root_container))
    assert sum(type(v).__name__ == "Spatial3DView" for v in views) == 2
    entities = set(recording.rows) | {"/master", "/slave"}
    for view in views:
        shown = [str(view.origin)]
        if isinstance(view.contents, list):  # explicit entities instead of $origin/**
            shown = [str(c) for c in view.contents]
        for path in shown:
            assert any(e == path or e.startswith(path + "/") for e in entities), path


@pytest.mark.slow
def test_report_writes_pngs_and_pages_from_the_recording(run_dir, tmp_path):
    config, run, out = run_dir
    result = report(out, tmp_path / "rep")
    names = sorted(p.name for p in result.images)
    assert names == ["forces.png", "loop_timing.png", "lyapunov.png",
                     "orientation_error.png", "tracking_error.png"]
    for png in result.images:
        data = png.read_bytes()
        assert data.startswith(PNG_SIGNATURE) and len(data) > 5000, png
    expected = build_summary(run.records, config, {})["metrics"]
    assert result.summary["metrics"] == expected
    assert json.loads(result.summary_json.read_text())["metrics"] == expected
    md, page = result.markdown.read_text(), result.html.read_text()
    for name in ("position_rms_mm", "orientation_rms"):
        assert name in md and name in page
    assert all(f"]({n})" in md for n in names)
    assert page.count("data:image/png;base64,") == len(names)


def test_find_rrd_accepts_a_file_or_a_run_directory(run_dir, tmp_path):
    _, _, out = run_dir
    assert find_rrd(out) == out / "recording.rrd"
    assert find_rrd(out / "recording.rrd") == out / "recording.rrd"
    with pytest.raises(FileNotFoundError, match=r"0 \.rrd"):
        find_rrd(tmp_path)


def test_replay_web_serves_the_recording_on_loopback(run_dir):
    _, _, out = run_dir
    port = free_port()
    proc = replay(out / "recording.rrd", web=True, web_port=port, grpc_port=free_port(),
                  wait=False)
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as r:
            assert r.status == 200 and "re_viewer" in r.read().decode()
    finally:
        proc.terminate()
        proc.wait(10)
    with pytest.raises(ConnectionRefusedError):  # the server itself ended, not a wrapper
        socket.create_connection(("127.0.0.1", port), timeout=5)


@pytest.mark.slow
def test_sigterm_to_teleop_replay_ends_its_web_server(run_dir):
    _, _, out = run_dir
    port = free_port()
    cli = subprocess.Popen(
        [sys.executable, "-c", "from services.cli import app; app()", "replay",
         str(out / "recording.rrd"), "--web", "--web-port", str(port),
         "--grpc-port", str(free_port())],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        for line in cli.stdout:  # blocks until the server says it serves
            if line.startswith("web viewer:"):
                break
        socket.create_connection(("127.0.0.1", port), timeout=5).close()
        cli.send_signal(signal.SIGTERM)
        assert cli.wait(20) == 0
    finally:
        if cli.poll() is None:
            cli.kill()
            cli.wait(10)
    with pytest.raises(ConnectionRefusedError):  # the rerun child did not outlive us
        socket.create_connection(("127.0.0.1", port), timeout=5)


def test_replay_of_a_missing_file_fails_cleanly(tmp_path):
    with pytest.raises(FileNotFoundError, match="file"):
        replay(tmp_path / "none.rrd")


@pytest.mark.slow
def test_cli_report_command(run_dir, tmp_path):
    _, _, out = run_dir
    app = typer.Typer()
    app.callback()(lambda: None)
    register(app)
    result = CliRunner().invoke(app, ["report", str(out), "--out", str(tmp_path / "cli")])
    assert result.exit_code == 0, result.output
    assert "position_rms_mm" in result.output and (tmp_path / "cli" / "report.html").exists()
    missing = CliRunner().invoke(app, ["report", str(tmp_path / "nothing")])
    assert missing.exit_code == 2


def _app():
    app = typer.Typer()
    app.callback()(lambda: None)
    register(app)
    return app


@pytest.mark.slow
def test_report_writes_into_the_run_folder_by_default(run_dir, tmp_path, monkeypatch):
    _, _, out = run_dir
    monkeypatch.chdir(tmp_path)  # not into ./report of wherever it is run
    result = CliRunner().invoke(_app(), ["report", str(out / "recording.rrd")])
    assert result.exit_code == 0, result.output
    assert (out / "report" / "report.html").exists() and not (tmp_path / "report").exists()
    assert str(out / "report" / "report.html") in result.output


def test_replay_without_a_display_says_to_use_the_web_viewer(run_dir, monkeypatch):
    _, _, out = run_dir
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    result = CliRunner().invoke(_app(), ["replay", str(out / "recording.rrd")])
    assert result.exit_code == 2
    assert "no display here" in result.output and "--web" in result.output


@pytest.mark.parametrize("kind", ["garbage", "empty", "truncated_head", "truncated_tail"])
def test_report_and_replay_refuse_a_file_that_is_no_recording(run_dir, tmp_path, kind):
    _, _, out = run_dir
    data = (out / "recording.rrd").read_bytes()
    bad = tmp_path / "bad.rrd"
    bad.write_bytes({"garbage": bytes(range(256)) * 20, "empty": b"",
                     "truncated_head": data[:100],
                     "truncated_tail": data[:len(data) - 1000]}[kind])
    result = CliRunner().invoke(_app(), ["report", str(bad), "--out", str(tmp_path / "rep")])
    assert result.exit_code == 2, result.output
    assert "error:" in result.output and str(bad) in result.output
    assert "Traceback" not in result.output and isinstance(result.exception, SystemExit)
    if kind in ("garbage", "empty"):  # a truncated recording can still be viewed
        served = CliRunner().invoke(_app(), ["replay", "--web", str(bad)])
        assert served.exit_code == 2 and "not a Rerun recording" in served.output


SCENARIO_RESULT = {
    "scenario": "blackout_contact", "passed": True,
    "assertions": [
        {"name": "hold_within cut", "passed": True, "value": 12, "bound": 25},
        {"name": "metric position_rms_mm", "passed": False, "value": 9.5, "bound": 5.0,
         "known_failure": "the blackout's own error"},
        {"name": "ages", "passed": None, "value": None, "bound": None,
         "skipped": "realtime only"},
    ],
}


@pytest.mark.slow
def test_a_scenario_runs_report_takes_its_assertions_as_the_verdict(run_dir, tmp_path):
    """The demo's bounds do not apply to a scenario run: n/a, and the verdict is the
    scenario's (here PASSED, whatever the demo bounds would say)."""
    _, _, out = run_dir
    run = tmp_path / "scenario-run"
    run.mkdir()
    (run / "recording.rrd").write_bytes((out / "recording.rrd").read_bytes())
    (run / "scenario.json").write_text(json.dumps(SCENARIO_RESULT))
    result = report(run, tmp_path / "rep")
    v = result.summary["verdict"]
    assert (v["source"], v["name"], v["passed"]) == ("scenario", "blackout_contact", True)
    assert [i["verdict"] for i in v["items"]] == ["PASS", "XFAIL", "SKIP"]
    md = result.markdown.read_text()
    assert "Verdict: PASSED (scenario blackout_contact: its assertions)" in md
    assert "| force_reflection_error_pct |" in md and "n/a (demo: ≤ 5.0) | n/a |" in md
    assert "| FAIL |" not in md and "| pass |" not in md
    assert json.loads(result.summary_json.read_text())["verdict"]["passed"] is True
    cli = CliRunner().invoke(_app(), ["report", str(run), "--out", str(tmp_path / "c")])
    assert cli.exit_code == 0 and "verdict: PASSED (scenario blackout_contact)" in cli.output
    failing = dict(SCENARIO_RESULT, assertions=SCENARIO_RESULT["assertions"][:1] + [
        {"name": "hold_within cut", "passed": False, "value": 99, "bound": 25}])
    again = report(run, tmp_path / "rep2", scenario=failing)
    assert again.summary["verdict"]["passed"] is False
    assert "Verdict: FAILED (scenario blackout_contact" in again.markdown.read_text()


@pytest.mark.slow
def test_any_other_runs_report_takes_the_demo_bounds_as_the_verdict(run_dir, tmp_path):
    from teleop_records.summary import check_thresholds

    _, _, out = run_dir
    result = report(out, tmp_path / "rep")
    v = result.summary["verdict"]
    failures = check_thresholds(result.summary)
    assert v["source"] == "demo bounds" and v["passed"] is (not failures)
    assert [i["name"] for i in v["items"]] == failures
    word = "PASSED" if not failures else "FAILED"
    assert f"Verdict: {word} (the demo's bounds" in result.markdown.read_text()


@pytest.mark.slow
def test_report_plots_mark_the_fault_windows_of_a_scenario(run_dir, tmp_path, monkeypatch):
    """A scenario result beside the recording: its timeline entries become hatched bands
    with their labels in the tracking, force and orientation plots."""
    from dashboards import plots

    _, _, out = run_dir
    events = [{"label": "blackout", "start": 300, "end": 500},
              {"label": "kill slave", "start": 900, "end": None}]
    drawn: list = []
    real = plots._shade_events

    def spy(axes, evs, period_s):
        real(axes, evs, period_s)
        drawn.append([t.get_text().strip() for t in axes[0].texts])

    monkeypatch.setattr(plots, "_shade_events", spy)
    scenario = {"scenario": "x", "passed": True, "assertions": [], "events": events}
    report(out, tmp_path / "rep", scenario=scenario)
    assert drawn == [["blackout", "kill slave"]] * 3


def test_shaded_events_are_bands_and_lines_on_every_axis():
    from dashboards import plots

    _fig, axes = plots.new_figure(2)
    plots._shade_events(axes, [{"label": "stall", "start": 100, "end": 160},
                               {"label": "kill", "start": 400, "end": None}], 0.001)
    for ax in axes:
        (band,) = [p for p in ax.patches if p.get_hatch() == "//"]
        x0, x1 = band.get_x(), band.get_x() + band.get_width()
        assert (x0, x1) == pytest.approx((0.1, 0.16))
        assert [line.get_xdata()[0] for line in ax.lines] == [pytest.approx(0.4)]


def test_what_the_mission_names_is_visible_without_a_click():
    """Poses (both 3D views), δε̂, torques and loop timing sit in no tab group."""
    import rerun.blueprint as rrb

    def walk(container, in_tabs=False):
        for item in container.contents:
            if hasattr(item, "origin"):
                yield item, in_tabs
            else:
                yield from walk(item, in_tabs or isinstance(item, rrb.Tabs))

    shown = {str(view.name): tabbed for view, tabbed in walk(teleop_blueprint().root_container)}
    must = ["Master site (master base frame)", "Slave site (common frame)",
            "Position error slave − master (mm)", "δε̂, eq. 15 (unitless, |δε̂| = sin θ/2)",
            "Joint torques, master (N·m)", "Joint torques, slave (N·m)",
            "Loop period and compute time (µs)", "Safety states and operator phase"]
    assert {name: shown.get(name) for name in must} == dict.fromkeys(must, False)
