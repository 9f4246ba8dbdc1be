"""Headless Chromium driven over the DevTools protocol on a pipe (``--remote-debugging-pipe``:
JSON messages ending in NUL on file descriptors 3 and 4), standard library only: open a page,
evaluate JavaScript, take screenshots. Used to check the web viewer renders a recording
(``tests/system/test_web_viewer.py``) and to take screenshots of it by hand::

    python -m tests.support.browser URL shot.png [--wait-js EXPR] [--timeout 60]

Chromium is Debian's (``apt-get install chromium``, ``/usr/bin/chromium``); WebGL runs on
SwiftShader (CPU), so no GPU or display is needed. Loopback pages only: the browser is
started with background networking, component updates and sync off.
"""

from __future__ import annotations

import argparse
import base64
import fcntl
import json
import os
import select
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["Browser", "BrowserError", "chromium_executable"]

FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-extensions", "--disable-dev-shm-usage", "--mute-audio",
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
)


class BrowserError(RuntimeError):
    """The browser exited, answered with an error, or a wait timed out."""


def chromium_executable() -> str | None:
    """Debian's chromium (``CHROMIUM`` overrides), or None if not installed."""
    override = os.environ.get("CHROMIUM")
    if override:
        return override if Path(override).exists() else None
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    return None


class Browser:
    """One headless Chromium with one page (``with Browser() as b: b.open(url)``)."""

    def __init__(self, width: int = 1600, height: int = 1000, executable: str | None = None,
                 extra_flags: tuple[str, ...] = ()) -> None:
        exe = executable or chromium_executable()
        if exe is None:
            raise FileNotFoundError("chromium is not installed (apt-get install chromium)")
        self._profile = tempfile.TemporaryDirectory(prefix="teleop-chromium-")
        # Our ends stay here; the child's ends go to fds >= 10 (so that neither is 3 or 4),
        # and a trampoline moves them onto fds 3 (commands) and 4 (answers), then execs.
        r, self._out = os.pipe()
        self._in, w = os.pipe()
        to_child_r, from_child_w = (fcntl.fcntl(fd, fcntl.F_DUPFD_CLOEXEC, 10) for fd in (r, w))
        os.close(r)
        os.close(w)
        trampoline = (f"import os, sys; os.dup2({to_child_r}, 3); os.dup2({from_child_w}, 4); "
                      f"os.close({to_child_r}); os.close({from_child_w}); "
                      "os.execv(sys.argv[1], sys.argv[1:])")
        self.proc = subprocess.Popen(
            [sys.executable, "-c", trampoline, exe, *FLAGS, *extra_flags,
             "--remote-debugging-pipe", f"--user-data-dir={self._profile.name}",
             f"--window-size={width},{height}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            pass_fds=(to_child_r, from_child_w), start_new_session=True,
        )
        os.close(to_child_r)
        os.close(from_child_w)
        self._buf = b""
        self._next_id = 0
        self.console: list[str] = []
        self.session: str | None = None
        self.width, self.height = width, height

    # ----------------------------------------------------------------- protocol
    def _read_message(self, deadline: float) -> dict:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._in], [], [], left)[0]:
                raise BrowserError("no answer from chromium in time")
            chunk = os.read(self._in, 1 << 16)
            if not chunk:
                raise BrowserError(f"chromium exited (code {self.proc.poll()})")
            self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        return json.loads(raw)

    def _note_event(self, msg: dict) -> None:
        if msg.get("method") == "Runtime.consoleAPICalled":
            args = msg["params"].get("args", [])
            self.console.append(" ".join(str(a.get("value", a.get("description", "")))
                                         for a in args))

    def call(self, method: str, params: dict | None = None, *, session: bool = True,
             timeout_s: float = 30.0) -> dict:
        """Send one command (to the page's session unless ``session=False``); its result."""
        self._next_id += 1
        msg = {"id": self._next_id, "method": method, "params": params or {}}
        if session and self.session is not None:
            msg["sessionId"] = self.session
        os.write(self._out, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout_s
        while True:
            answer = self._read_message(deadline)
            if answer.get("id") == self._next_id:
                if "error" in answer:
                    raise BrowserError(f"{method}: {answer['error']}")
                return answer.get("result", {})
            self._note_event(answer)

    # ----------------------------------------------------------------- page
    def open(self, url: str) -> None:
        """Attach to the page and navigate it to ``url``."""
        targets = self.call("Target.getTargets", session=False)["targetInfos"]
        page = next(t for t in targets if t["type"] == "page")
        self.session = self.call("Target.attachToTarget", {
            "targetId": page["targetId"], "flatten": True}, session=False)["sessionId"]
        self.call("Runtime.enable")
        self.call("Page.enable")
        self.call("Emulation.setDeviceMetricsOverride", {
            "width": self.width, "height": self.height, "deviceScaleFactor": 1,
            "mobile": False})
        self.call("Page.navigate", {"url": url})

    def evaluate(self, expression: str, timeout_s: float = 30.0):
        """Value of a JavaScript expression (promises awaited); a thrown error raises."""
        result = self.call("Runtime.evaluate", {
            "expression": expression, "returnByValue": True, "awaitPromise": True},
            timeout_s=timeout_s)
        if "exceptionDetails" in result:
            details = result["exceptionDetails"]
            text = details.get("exception", {}).get("description") or details.get("text")
            raise BrowserError(f"javascript: {text}")
        return result["result"].get("value")

    def wait_for(self, expression: str, timeout_s: float = 60.0):
        """Wait until ``expression`` is truthy (errors count as false); its value. The page
        checks it itself at every frame it draws (one promise, awaited by Chromium)."""
        js = ("new Promise(resolve => { const check = () => { let v; try { v = (" + expression
              + "); } catch (e) { v = undefined; } if (v) resolve(v); "
              "else requestAnimationFrame(check); }; check(); })")
        deadline = time.monotonic() + timeout_s
        last: Exception | None = None
        while (left := deadline - time.monotonic()) > 0:
            try:  # an error here (a navigation replaced the page's context): ask the new page
                return self.evaluate(js, timeout_s=left)
            except (BrowserError, TimeoutError) as exc:
                last = exc
            if self.proc.poll() is not None:
                raise BrowserError(f"chromium exited (code {self.proc.returncode})")
        raise BrowserError(f"timed out after {timeout_s} s waiting for {expression!r}"
                           + (f" (last error: {last})" if last else ""))

    def next_frame(self, frames: int = 1, timeout_s: float = 30.0) -> None:
        """Return once the page has drawn ``frames`` more frames (what it shows can only
        change then)."""
        self.evaluate("new Promise(resolve => { let n = " + str(int(frames)) + "; const f = "
                      "() => (--n > 0 ? requestAnimationFrame(f) : resolve(true)); "
                      "requestAnimationFrame(f); })", timeout_s=timeout_s)

    def wait_for_python(self, condition, timeout_s: float = 60.0, frames: int = 30):
        """Call ``condition()`` (which may talk to the page) until it is truthy; its value.
        Between two calls the page draws ``frames`` frames. Raises ``BrowserError`` on
        timeout or if the browser exits."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            value = condition()
            if value:
                return value
            if self.proc.poll() is not None:
                raise BrowserError(f"chromium exited (code {self.proc.returncode})")
            # The frames within this wait's own budget (not next_frame's 30 s): on a loaded
            # machine SwiftShader drew 30 frames of the viewer in more than 30 s (CI,
            # 2026-12-22), while the 180 s the caller allowed had not run out.
            self.next_frame(frames, timeout_s=max(deadline - time.monotonic(), 1.0))
        raise BrowserError(f"timed out after {timeout_s} s waiting for {condition!r}")

    def screenshot(self, path: str | Path | None = None) -> bytes:
        """PNG of the page (also written to ``path`` if given)."""
        data = base64.b64decode(self.call("Page.captureScreenshot", {"format": "png"})["data"])
        if path is not None:
            Path(path).write_bytes(data)
        return data

    # ----------------------------------------------------------------- lifecycle
    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.call("Browser.close", session=False, timeout_s=5.0)
                self.proc.wait(10)
            except (BrowserError, OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait(10)
        for fd in (self._in, self._out):
            try:
                os.close(fd)
            except OSError:
                pass
        self._profile.cleanup()

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Screenshot a page in headless Chromium.")
    parser.add_argument("url")
    parser.add_argument("out", type=Path)
    parser.add_argument("--wait-js", default="document.readyState == 'complete'",
                        help="JavaScript expression to wait for before the screenshot")
    parser.add_argument("--settle-frames", type=int, default=120,
                        help="frames the page draws after the condition holds (rendering)")
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--size", default="1600x1000")
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.size.split("x"))
    with Browser(width, height) as browser:
        browser.open(args.url)
        browser.wait_for(args.wait_js, args.timeout)
        browser.next_frame(args.settle_frames)
        browser.screenshot(args.out)
    print(args.out)


if __name__ == "__main__":  # pragma: no cover
    main()
