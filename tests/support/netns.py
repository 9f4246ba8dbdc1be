"""Test hosts on one machine: Linux network namespaces joined by veth pairs.

Each namespace is a "host" with its own interfaces, addresses and loopback; a veth pair is a
cable between two of them. Addresses are private (``10.213.<link>.1`` / ``.2``, one /24 per
link) and exist only inside these namespaces, which are created for one run and deleted at
the end (also after a failure: use the context manager). Needs ``ip`` (iproute2) and the
right to create namespaces (root); :func:`netns_unavailable` says why not.

    with Hosts() as hosts:
        rtr, op = hosts.add("rtr"), hosts.add("op")
        a, b = hosts.link(rtr, op)                 # "10.213.1.1", "10.213.1.2"
        spawn("x", argv, prefix_cmd=hosts.exec_prefix(op))
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import uuid

__all__ = ["Hosts", "netns_unavailable"]

SUBNET = "10.213"


def _ip(*args: str) -> None:
    result = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10)
    if result.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {result.stderr.strip()}")


def netns_unavailable() -> str | None:
    """``None`` if namespaces and veth pairs can be made here, else the reason."""
    if shutil.which("ip") is None:
        return "the 'ip' command (iproute2) is not installed"
    try:
        with Hosts() as hosts:
            a, b = hosts.add("pa"), hosts.add("pb")
            hosts.link(a, b)
    except (RuntimeError, OSError, subprocess.TimeoutExpired) as exc:
        return f"network namespaces are not permitted here: {exc}"
    return None


class Hosts:
    """Namespaces and links made by this object, removed by :meth:`close`."""

    def __init__(self, tag: str | None = None) -> None:
        self.tag = tag or "tn" + uuid.uuid4().hex[:6]
        self.namespaces: list[str] = []
        self.links = 0

    def add(self, name: str) -> str:
        """A new namespace ``<tag>-<name>`` with its loopback up; returns its full name."""
        full = f"{self.tag}-{name}"
        _ip("netns", "add", full)
        self.namespaces.append(full)
        _ip("-n", full, "link", "set", "lo", "up")
        return full

    def link(self, a: str, b: str) -> tuple[str, str]:
        """A veth pair between namespaces ``a`` and ``b``; returns their addresses."""
        self.links += 1
        k = self.links
        if k > 250:
            raise RuntimeError("link: too many links")
        dev_a, dev_b = f"{self.tag}{k}a", f"{self.tag}{k}b"
        addr_a, addr_b = f"{SUBNET}.{k}.1", f"{SUBNET}.{k}.2"
        _ip("link", "add", dev_a, "netns", a, "type", "veth", "peer", "name", dev_b,
            "netns", b)
        for ns, dev, addr in ((a, dev_a, addr_a), (b, dev_b, addr_b)):
            _ip("-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
            _ip("-n", ns, "link", "set", dev, "up")
        return addr_a, addr_b

    @staticmethod
    def exec_prefix(ns: str) -> list[str]:
        """The command prefix that runs a program on host ``ns``."""
        return ["ip", "netns", "exec", ns]

    def pids(self, ns: str) -> list[int]:
        """Processes still running in namespace ``ns`` (all started by this run)."""
        out = subprocess.run(["ip", "netns", "pids", ns], capture_output=True, text=True)
        return [int(p) for p in out.stdout.split()]

    def close(self) -> None:
        """Delete every namespace made here (their veth ends go with them). A process still
        running in one (only this run's: the namespace was made here) is killed first, or
        it would keep the namespace's network alive after its name is gone."""
        errors = []
        for ns in reversed(self.namespaces):
            for pid in self.pids(ns):
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            try:
                _ip("netns", "del", ns)
            except (RuntimeError, subprocess.TimeoutExpired) as exc:
                errors.append(str(exc))
        self.namespaces.clear()
        if errors:
            raise RuntimeError("; ".join(errors))

    def __enter__(self) -> Hosts:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
