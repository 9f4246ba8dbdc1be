"""The site link: a site's hardware and controller, one machine, one datagram each way.

A site's two loops exchange ``hw/joint_state`` and ``hw/torque_cmd`` every tick. Over
Zenoh each message passes two helper threads (the sender's and the receiver's Zenoh
threads) before the loop sees it; on the 2-core reference machine that transport alone
cost 0.65-0.79 core for the four loops of a cell doing nothing else, and 0.38-0.41 core
with the site-local pair on Unix datagram sockets written and read by the loop threads
themselves (docs/performance.md, "What the targets need"). With ``transport.site_link =
"unix"`` (the default) a cell sends those two streams here in both clocks, with the same
bytes (docs/protocol.md): the receiver's filter, counters and fault channels are the same.

- :class:`SiteLinkSource` (receiver): binds the stream's socket file; the
  :class:`~services.transport.polled.PolledSubscription` interface (``try_recv``,
  ``recv``, ``is_wake``, ``wake``, ``undeclare``), so an ``Inbox`` takes it as its source.
- :class:`SiteLinkPublisher` (sender): ``put`` never blocks; a datagram that finds no
  receiver, or a receiver whose queue is full, is dropped and counted (as Zenoh's DROP
  congestion control does). The kernel queues ``net.unix.max_dgram_qlen`` datagrams per
  socket (10 by default): a realtime loop that is 10 ticks behind has lost the older ones,
  and it takes the newest anyway. In lockstep the publisher keeps what did not fit (a
  ``backlog``) and sends it first at its next put: a receiver stopped for seconds (a frozen
  controller, while its hardware goes on after each lockstep timeout and re-sends every
  ``RESEND_S``) still gets every tick's message, in order, as Zenoh's routers deliver them.

The sockets live in a directory only this user can enter (0700), named by a hash of the
Zenoh key, so that two cells (or two test runs) never meet: ``socket_path(dir, key)``.
"""

from __future__ import annotations

import hashlib
import os
import socket
import tempfile
import threading
import time
from collections import deque
from pathlib import Path

__all__ = ["SiteLinkPublisher", "SiteLinkSource", "TeePublisher", "default_dir", "socket_path"]

#: Larger than any message of the protocol (docs/protocol.md: 4096 bytes at most).
_MAX_DATAGRAM = 8192


def default_dir() -> Path:
    """``$TMPDIR/teleop-<uid>``: where the site links' sockets go unless configured."""
    return Path(tempfile.gettempdir()) / f"teleop-{os.getuid()}"


def socket_path(directory: str | Path, key: str) -> Path:
    """The socket of Zenoh key ``key`` in ``directory`` (created 0700 if missing)."""
    d = Path(directory)
    d.mkdir(mode=0o700, parents=True, exist_ok=True)
    if d.stat().st_uid != os.getuid() or d.stat().st_mode & 0o077:
        raise PermissionError(f"transport.site_link_dir: {d} must be private to this user "
                              "(owned by it, mode 0700)")
    digest = hashlib.sha256(key.encode()).hexdigest()[:24]
    return d / f"{digest}.sock"


class SiteLinkSource:
    """The receiving end of one site-local stream; only the owning thread receives."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.unlink(missing_ok=True)  # a previous run's (or a restarted one's) socket
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self._sock.bind(str(self.path))
        os.chmod(self.path, 0o600)
        self._inode = self.path.stat().st_ino
        self._waker = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self._wake_lock = threading.Lock()
        self._token = b"\x00wake" + os.urandom(12)
        self._closed = False

    def try_recv(self) -> bytes | None:
        """The oldest queued datagram, or ``None`` if there is none."""
        if self._closed:
            return None
        try:
            return self._sock.recv(_MAX_DATAGRAM, socket.MSG_DONTWAIT)
        except BlockingIOError:
            return None
        except OSError:
            self._closed = True
            return None

    def recv(self) -> bytes | None:
        """Block (the GIL released) until a datagram or a wake-up; ``None`` once closed."""
        if self._closed:
            return None
        try:
            return self._sock.recv(_MAX_DATAGRAM)
        except OSError:
            self._closed = True
            return None

    def is_wake(self, payload: bytes) -> bool:
        return payload == self._token

    def wake(self) -> None:
        """Make a blocked :meth:`recv` return (a wake-up payload); from any thread."""
        with self._wake_lock:
            if self._closed:
                return
            try:
                self._waker.sendto(self._token, str(self.path))
            except OSError:
                pass  # queue full: the receiver has datagrams to wake it anyway

    @property
    def closed(self) -> bool:
        return self._closed

    def undeclare(self) -> None:
        """Close the socket and remove its file (unless a restarted receiver owns it now)."""
        with self._wake_lock:
            if self._sock.fileno() < 0:
                return
            self._closed = True
            self._sock.close()
            self._waker.close()
            try:
                if self.path.stat().st_ino == self._inode:
                    self.path.unlink()
            except FileNotFoundError:
                pass

    def __enter__(self) -> SiteLinkSource:
        return self

    def __exit__(self, *exc) -> None:
        self.undeclare()


class SiteLinkPublisher:
    """The sending end of one site-local stream (the ``put``/``wait_matched`` of a Zenoh
    publisher, as :class:`~services.wire.StreamPublisher` uses it)."""

    def __init__(self, path: Path, backlog: int = 0) -> None:
        self.path = Path(path)
        self._address = str(self.path)
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self._sock.setblocking(False)
        self.dropped = 0
        self._backlog: deque[bytes] = deque()
        self._backlog_max = backlog

    def put(self, payload: bytes) -> None:
        """Send one datagram; never blocks. No receiver: dropped (counted). The receiver's
        queue full: dropped, or with a ``backlog`` (lockstep, where every message counts)
        kept, up to that many, and sent first by the next ``put`` that finds room."""
        backlog = self._backlog
        if backlog and not self.flush():
            self._keep(payload)
            return
        try:
            self._sock.sendto(payload, self._address)
        except BlockingIOError:
            self._keep(payload)
        except OSError:  # FileNotFoundError, ConnectionRefusedError: no receiver
            self.dropped += 1

    def _keep(self, payload: bytes) -> None:
        if not self._backlog_max:
            self.dropped += 1
            return
        if len(self._backlog) >= self._backlog_max:
            self._backlog.popleft()
            self.dropped += 1
        self._backlog.append(payload)

    def flush(self) -> bool:
        """Send the backlog, oldest first, as far as the receiver's queue has room; True
        once it is empty."""
        backlog = self._backlog
        while backlog:
            try:
                self._sock.sendto(backlog[0], self._address)
            except BlockingIOError:
                return False
            except OSError:  # the receiver is gone: what it would have read is lost
                self.dropped += len(backlog)
                backlog.clear()
                return True
            backlog.popleft()
        return True

    def wait_matched(self, timeout: float) -> bool:
        """Start-up: until the receiver's socket exists (polled every 10 ms)."""
        deadline = time.monotonic() + timeout
        while not self.path.exists():
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.01)
        return True

    def undeclare(self) -> None:
        self._sock.close()


class TeePublisher:
    """One stream put on the site link and on Zenoh (a lockstep hardware's joint states:
    its controller reads the link, the other site's hardware paces itself on Zenoh)."""

    def __init__(self, link: SiteLinkPublisher, zenoh) -> None:
        self.link, self.zenoh = link, zenoh

    def put(self, payload: bytes) -> None:
        self.link.put(payload)
        self.zenoh.put(payload)

    def wait_matched(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        return self.link.wait_matched(timeout) and self.zenoh.wait_matched(
            max(0.0, deadline - time.monotonic()))
