"""``teleop demo --viewer web`` (the real entry point, real processes): it prints the live
viewer's address at the start, the paths it wrote at the end, and then serves the recording
at the same address until Ctrl-C, also when it was started with SIGINT ignored."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import urllib.request

import pytest

from services.transport.ports import free_port
from tests.support.configs import unique_prefix

pytestmark = pytest.mark.timeout(240)


@pytest.mark.slow
def test_demo_with_the_web_viewer_prints_it_and_keeps_serving_until_ctrl_c(tmp_path):
    web, grpc = free_port(), free_port()
    rrd = tmp_path / "run" / "recording.rrd"
    argv = [sys.executable, "-m", "services.cli", "demo", "--viewer", "web", "--record",
            str(rrd), "--summary-json", str(tmp_path / "run" / "summary.json"),
            "--set", "run.max_ticks=300",
            "--set", f"transport.prefix={unique_prefix()}",
            "--set", f"recorder.sinks.web_port={web}",
            "--set", f"recorder.sinks.web_grpc_port={grpc}"]
    # Started with SIGINT ignored, as a non-interactive shell starts a background job (CI's
    # own runner may be one): Ctrl-C must still end the serving.
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    lines: list[str] = []
    serving, dumped = threading.Event(), threading.Event()

    def read() -> None:
        for line in proc.stdout:
            lines.append(line.rstrip())
            if line.startswith("web viewer: "):
                serving.set()
            if "_run_module_as_main" in line:  # the main thread's last frame (SIGUSR1's dump)
                dumped.set()

    threading.Thread(target=read, daemon=True).start()
    try:
        assert serving.wait(180), "\n".join(lines[-30:])
        page = urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=10)
        assert page.status == 200
        proc.send_signal(signal.SIGINT)
        try:
            code = proc.wait(30)
        except subprocess.TimeoutExpired:  # where it is stuck: every thread's stack
            proc.send_signal(signal.SIGUSR1)
            dumped.wait(10.0)
            pytest.fail("not ended 30 s after Ctrl-C:\n" + "\n".join(lines[-80:]))
        assert code in (0, 1), "\n".join(lines[-30:])  # 1: a metric out of bounds
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    text = "\n".join(lines)
    assert f"live viewer: http://127.0.0.1:{web}/" in text
    assert f"recording: {rrd}" in text and f"summary: {tmp_path / 'run' / 'summary.json'}" in text
    assert "serving its recording until Ctrl-C" in text
    with pytest.raises(OSError):  # the server ended with the command
        urllib.request.urlopen(f"http://127.0.0.1:{web}/", timeout=5)
