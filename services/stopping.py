"""Stopping a process on SIGINT/SIGTERM: idempotent and bounded.

Shared by the router (:mod:`services.router`) and every service
(``ServiceRuntime.install_signal_handlers``). ``install(stop)`` arranges that

* the signal handler takes **no lock**: the C-level handler writes the signal's number to
  a non-blocking pipe (:func:`signal.set_wakeup_fd`) and the Python-level handler only
  counts. Setting a :class:`threading.Event` from the handler, as before, takes the event's
  lock in the main thread; when a second signal arrived while the main thread was inside
  ``Event.wait``/``set`` holding that lock, the handler waited for it forever (the router
  hung, without logging "stopping", in 4 of 8 double stops);
* a *watcher* thread reads the pipe and sets ``stop`` (an ordinary thread taking the
  event's lock, so no deadlock), and logs the request. It hears the signal even while the
  main thread is blocked in native code (Zenoh), since the pipe is written by the C handler;
* a second or third signal while stopping is **ignored**: the first one's Python-level
  handler sets the stop signals to ``SIG_IGN`` (signals that reach the C handler before it
  runs are logged as ignored by the watcher);
* the stop is **bounded**: if the process is still alive ``grace_s`` after the first signal
  (a service waiting 30 s for its peers at start-up, a close that hangs), the watcher ends
  it with ``os._exit(128 + signal)``, the exit status of a process killed by that signal
  in a shell. ``TELEOP_STOP_GRACE_S`` overrides :data:`STOP_GRACE_S`.

One watcher per process (``install`` again re-targets it); signal handlers can only be set
from the main thread, elsewhere ``install`` does nothing and returns ``None``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import select
import signal
import sys
import threading
import time
from collections.abc import Iterable

__all__ = ["GRACE_ENV", "STOP_GRACE_S", "StopHandle", "install"]

log = logging.getLogger(__name__)

#: How long a process has from its first SIGINT/SIGTERM to exit before it is ended: a
#: service's clean stop (last telemetry batch, presence, Zenoh session) takes 0.3-0.6 s.
STOP_GRACE_S = 1.5
GRACE_ENV = "TELEOP_STOP_GRACE_S"

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopHandle:
    """The process's stop machinery (see the module docstring); :func:`install` makes it."""

    def __init__(self) -> None:
        self._read_fd, self._write_fd = os.pipe()
        os.set_blocking(self._write_fd, False)
        self.stop: threading.Event = threading.Event()
        self.name = "process"
        self.grace_s = STOP_GRACE_S
        self.signals: tuple[int, ...] = _SIGNALS
        #: Signals received (counted by the Python-level handler; no lock).
        self.received = 0
        #: The first stop signal, once the watcher has seen it.
        self.first: int | None = None
        self._previous: dict[int, object] = {}
        self._previous_fd: int | None = None
        self._installed = False
        self._watcher = threading.Thread(target=self._watch, name="stop-watcher", daemon=True)
        self._watcher.start()

    # -- main thread -------------------------------------------------------------------------

    def _handler(self, signum, frame) -> None:
        """No lock, no I/O (the C handler has written the pipe already): count, and ignore
        the stop signals from now on. ``SIG_IGN`` also holds through the interpreter's exit,
        where Python would otherwise restore the default action and a late second signal
        would kill a process that is stopping cleanly."""
        self.received += 1
        for sig in self.signals:
            signal.signal(sig, signal.SIG_IGN)

    def _install(self, stop: threading.Event, name: str, grace_s: float,
                 signals: Iterable[int]) -> None:
        self.stop, self.name, self.grace_s = stop, name, grace_s
        self.signals = tuple(signals)
        if not self._installed:
            self._previous_fd = signal.set_wakeup_fd(self._write_fd, warn_on_full_buffer=False)
        for sig in self.signals:
            previous = signal.signal(sig, self._handler)
            self._previous.setdefault(sig, previous)
        self._installed = True

    def uninstall(self) -> None:
        """Restore the previous handlers (main thread), unless a stop was requested: the
        process was told to end, further signals stay ignored and the grace stays armed."""
        if (not self._installed or self.received or self.first is not None
                or threading.current_thread() is not threading.main_thread()):
            return
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)
        self._previous.clear()
        signal.set_wakeup_fd(-1 if self._previous_fd is None else self._previous_fd)
        self._installed = False

    # -- watcher thread ----------------------------------------------------------------------

    def _read(self, timeout: float | None) -> bytes:
        ready, _, _ = select.select([self._read_fd], [], [], timeout)
        return os.read(self._read_fd, 64) if ready else b""

    def _watch(self) -> None:
        deadline = None
        while True:
            timeout = None if deadline is None else max(deadline - time.monotonic(), 0.0)
            try:
                data = self._read(timeout)
            except OSError:  # the pipe is gone (interpreter shutdown)
                return
            ours = [s for s in data if s in self.signals]
            if ours and self.first is None:
                self.first = ours[0]
                deadline = time.monotonic() + self.grace_s
                log.info("%s: stopping (exit within %.1f s)", signal.Signals(self.first).name,
                         self.grace_s)
                self.stop.set()
                ours = ours[1:]
            for again in ours:
                log.info("%s while stopping: ignored", signal.Signals(again).name)
            if deadline is not None and time.monotonic() >= deadline:
                self._force_exit()
                return

    def _force_exit(self) -> None:
        log.warning("%s still running %.1f s after %s: exiting now", self.name, self.grace_s,
                    signal.Signals(self.first).name)
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(128 + int(self.first))


_handle: StopHandle | None = None
_handle_lock = threading.Lock()


def _grace_from_env(default: float) -> float:
    text = os.environ.get(GRACE_ENV)
    if not text:
        return default
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0.0 < value <= 600.0:
        log.warning("%s=%r: not a number of seconds in (0, 600]; using %.1f s", GRACE_ENV, text,
                    default)
        return default
    return value


def install(stop: threading.Event, *, name: str = "process", grace_s: float | None = None,
            signals: Iterable[int] = _SIGNALS) -> StopHandle | None:
    """SIGINT/SIGTERM set ``stop`` (see the module docstring); ``None`` off the main thread.

    ``grace_s`` (default :data:`STOP_GRACE_S`, or ``$TELEOP_STOP_GRACE_S``): how long the
    process may take to exit after the first signal before it is ended."""
    global _handle
    if threading.current_thread() is not threading.main_thread():
        return None
    grace = _grace_from_env(STOP_GRACE_S if grace_s is None else grace_s)
    with _handle_lock:
        if _handle is None:
            _handle = StopHandle()
        _handle._install(stop, name, grace, signals)
    log.info("%s: stop signals handled from here on", name)  # what a supervisor can wait on
    return _handle
