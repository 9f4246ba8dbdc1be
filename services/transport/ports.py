"""A free TCP port on loopback: the one helper every service, benchmark and test uses."""

from __future__ import annotations

import socket

__all__ = ["free_port"]


def free_port() -> int:
    """A TCP port of 127.0.0.1 that was free a moment ago (bind to port 0, read, release).

    Another process may take it before the caller binds it; callers that start a listener
    on it retry or fail with the port in the message."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])
