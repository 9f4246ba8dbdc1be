"""Helpers for transport tests: free ports, a peer in another OS process (unique prefixes:
tests.support.configs)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

from services.transport.ports import free_port

PEER_SCRIPT = Path(__file__).with_name("transport_peer.py")
REPO_ROOT = Path(__file__).resolve().parents[2]

#: Generous bound for events that normally take milliseconds (start-up of a peer process
#: includes importing zenoh and pydantic on a loaded 2-core machine).
EVENT_TIMEOUT_S = 20.0


def loopback_endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


class PeerProcess:
    """tests/support/transport_peer.py running in its own process (echo + presence token)."""

    def __init__(self, prefix: str, connect: str, service: str = "echo") -> None:
        self.service = service
        env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
        cmd = [sys.executable, str(PEER_SCRIPT), "--prefix", prefix, "--connect", connect]
        self.proc = subprocess.Popen(
            [*cmd, "--service", service],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            env=env,
        )

    @property
    def name(self) -> str:
        """Its presence name."""
        return f"slave/{self.service}"

    def kill(self) -> None:
        """SIGKILL: no clean-up at all, the OS closes its sockets."""
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=EVENT_TIMEOUT_S)

    def stop(self) -> int:
        """Clean exit: close its stdin, it undeclares its token and closes its session."""
        if self.proc.poll() is None:
            self.proc.stdin.close()
        return self.proc.wait(timeout=EVENT_TIMEOUT_S)

    def diagnostics(self) -> str:
        """Exit code and stderr, for assertion messages (only once the process is gone)."""
        code = self.proc.poll()
        if code is None:
            return "peer still running"
        return f"peer exited {code}: {self.proc.stderr.read().decode(errors='replace')}"

    def close(self) -> None:
        if self.proc.poll() is None:
            self.kill()
        for stream in (self.proc.stdin, self.proc.stderr):
            if stream is not None and not stream.closed:
                stream.close()
