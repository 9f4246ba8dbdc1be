"""The web viewer, rendered for real: ``teleop replay FILE --web`` serves a recording on
loopback and headless Chromium (Debian's, WebGL on SwiftShader) opens the page.

Checked: the wasm viewer starts without panicking; the viewer's own store, saved back to RRD
from inside the page (``WebHandle.save_recording``), is the served recording (ids, both arms,
every tick of the per-tick streams); the screenshot is a rendered dashboard (many colours,
not a blank or loading page), the master arm is drawn in its colour in the master's 3D view
and the slave's orange links in the slave's. Skipped, with the reason, where chromium is not
installed; under CI (``CI`` set) a missing chromium fails instead, since ``.ci/run`` installs
it (tests/conftest.py, ``requires_system``).
"""

from __future__ import annotations

import base64

import numpy as np
import pytest
from PIL import Image
from rerun.chunk import RrdReader

from dashboards.record import APPLICATION_ID
from dashboards.recorder import paths
from dashboards.recorder.scene import ARM_COLOURS
from dashboards.report import replay
from services.procs.recorder_reference import record_reference
from services.transport.ports import free_port
from teleop_config.cell import load_config
from teleop_records.sink_config import SinkConfig
from tests.support.browser import Browser, BrowserError, chromium_executable

_MISSING = None if chromium_executable() is not None else (
    "chromium is not installed: the web viewer test needs a browser")
pytestmark = [pytest.mark.slow, pytest.mark.timeout(300),
              pytest.mark.requires_system(_MISSING)]

TICKS = 300
RECORDING_ID = "web-viewer-test"
WIDTH, HEIGHT = 1600, 1000

#: The viewer's active recording as base64 RRD (throws while there is none yet).
SAVE_JS = """(() => {
  const bytes = window._handle.save_recording();
  let s = "";
  for (let i = 0; i < bytes.length; i += 0x8000)
    s += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  return btoa(s);
})()"""


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """A short demo recording served by ``replay(..., web=True)``, the page open in Chromium.
    Yields (browser, rrd path, directory)."""
    out = tmp_path_factory.mktemp("web")
    config = load_config(overrides={"run.motion": "demo", "run.max_ticks": TICKS})
    record_reference(config, out / "recording.rrd", recording_id=RECORDING_ID)
    sinks = SinkConfig(web=True, web_port=free_port(), web_grpc_port=free_port())
    server = replay(out / "recording.rrd", web=True, web_port=sinks.web_port,
                    grpc_port=sinks.web_grpc_port, wait=False)
    try:
        with Browser(WIDTH, HEIGHT) as browser:
            browser.open(sinks.web_url)
            browser.wait_for("window._handle !== undefined", timeout_s=120)  # app started
            yield browser, out / "recording.rrd", out
    finally:
        server.terminate()
        server.wait(10)


def _temporal_rows(store) -> dict[str, int]:
    rows: dict[str, int] = {}
    for chunk in store.stream():
        if not chunk.is_static:
            rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
    return rows


def _store(path):
    reader = RrdReader(path)
    entry = reader.recordings()[0]
    return entry, reader.stream(store=entry).collect()


def _viewer_store(browser: Browser, rrd, out) -> tuple[object, object]:
    """Poll the page until its recording holds every row of every entity of the served file
    (rows per temporal entity equal); (recording entry, store)."""
    expected = _temporal_rows(_store(rrd)[1])
    path = out / "from_viewer.rrd"

    def complete() -> bool:
        try:
            path.write_bytes(base64.b64decode(browser.evaluate(SAVE_JS, timeout_s=60)))
        except BrowserError:  # no active recording yet
            return False
        if not RrdReader(path).recordings():  # the recording's store is not there yet
            return False
        return _temporal_rows(_store(path)[1]) == expected

    browser.wait_for_python(complete, timeout_s=180, frames=30)
    return _store(path)


def test_the_viewer_holds_the_served_recording(served):
    browser, rrd, out = served
    entry, store = _viewer_store(browser, rrd, out)
    assert (entry.application_id, entry.recording_id) == (APPLICATION_ID, RECORDING_ID)
    assert browser.evaluate("window._handle.has_panicked()") is False
    rows = _temporal_rows(store)
    static = {c.entity_path for c in store.stream() if c.is_static}
    per_tick = [paths.TOOL_SLAVE, paths.TOOL_MASTER, paths.FORCE_NORMS,
                paths.joint_path("master", "kraft_joint_1"),
                paths.joint_path("slave", "lbr_iiwa_joint_7"), "/records/tau_s"]
    assert {p: rows.get(p) for p in per_tick} == {p: TICKS for p in per_tick}
    assert any(p.startswith("/master/kraft_master/visual_geometries/") for p in static)
    assert any(p.startswith("/slave/lbr_iiwa/visual_geometries/") for p in static)
    assert {f"{paths.ENVIRONMENT}/table", f"{paths.ENVIRONMENT}/wall"} <= static


def _near(pixels: np.ndarray, rgb, tol: float) -> np.ndarray:
    """Pixels whose colour direction (chromaticity) is within ``tol`` of ``rgb``'s and that
    are not near-white or near-black (shading changes brightness, not hue)."""
    px = pixels[..., :3].astype(float)
    total = px.sum(axis=-1, keepdims=True)
    ref = np.asarray(rgb, dtype=float)
    chroma = np.divide(px, total, out=np.zeros_like(px), where=total > 0)
    ok = np.linalg.norm(chroma - ref / ref.sum(), axis=-1) < tol
    return ok & (total[..., 0] > 120) & (total[..., 0] < 700)


def _rendered(shot: np.ndarray) -> dict[str, float]:
    """Figures of a screenshot: distinct colours, master-coloured pixels in the master's 3D
    view (top left), iiwa-orange pixels in the slave's (top right)."""
    h, w = shot.shape[:2]
    top = slice(int(0.05 * h), int(0.55 * h))
    master_view, slave_view = shot[top, : w // 2], shot[top, w // 2:]
    colours = np.unique(shot[..., :3].reshape(-1, 3), axis=0).shape[0]
    return {
        "colours": colours,
        "master_px": int(_near(master_view, ARM_COLOURS["master"], 0.06).sum()),
        "slave_orange_px": int(_near(slave_view, (199, 134, 41), 0.06).sum()),
    }


def test_screenshot_shows_the_dashboard_with_both_arms(served):
    browser, rrd, out = served
    _viewer_store(browser, rrd, out)  # the data is in: now it must be drawn
    shot_path = out / "viewer.png"
    figures: dict[str, float] = {}

    def drawn() -> bool:
        browser.screenshot(shot_path)
        figures.update(_rendered(np.asarray(Image.open(shot_path).convert("RGB"))))
        return (figures["colours"] > 500 and figures["master_px"] > 500
                and figures["slave_orange_px"] > 500)

    try:
        browser.wait_for_python(drawn, timeout_s=120, frames=60)
    except BrowserError:
        pytest.fail(f"the viewer did not draw the recording: {figures} (see {shot_path})")


def test_the_served_recording_costs_no_cpu_while_nobody_watches(tmp_path):
    """Given the file on its command line, rerun's server kept a thread busy (0.65-0.85
    cores) as long as it served; fed the file over gRPC it idles (docs/recording.md)."""
    import subprocess

    from services.bench.procstat import process_cpu_s as _cpu_s

    rrd = tmp_path / "recording.rrd"
    config = load_config(overrides={"run.motion": "demo", "run.max_ticks": 100})
    record_reference(config, rrd, recording_id=RECORDING_ID)
    server = replay(rrd, web=True, web_port=free_port(), grpc_port=free_port(), wait=False)
    try:
        before = _cpu_s(server.pid)
        with pytest.raises(subprocess.TimeoutExpired):  # it keeps serving the 3 s
            server.wait(3.0)
        assert (_cpu_s(server.pid) - before) / 3.0 < 0.2
    finally:
        server.terminate()
        server.wait(10)
