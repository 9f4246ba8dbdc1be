"""A router or a publisher in its own OS process, for tests/services/test_security_processes.py.

    python tests/support/security_peer.py router  --listen tls/127.0.0.1:PORT --certs DIR \
        --prefix P [--policy policy.json] [--dictionary users.txt]
    python tests/support/security_peer.py publish --connect tls/127.0.0.1:PORT --prefix P \
        [--certs DIR --identity NAME] [--ca FILE] [--no-cert] [--no-mtls] \
        [--user U --password W] --key slave/pose [--key ...] [--put TEXT ...] \
        [--presence side/service ...]

Line protocol on stdout (one line each, flushed):
* ``READY <zid> [matched=<k>:<bool>,...]`` once the session is open and its presence tokens
  (``--presence``) are declared (a publisher first waits
  up to ``--match-timeout`` for a subscriber on each key; ``matched`` tells whether its puts
  will leave the process);
* ``REFUSED <error>`` (exit code 3) if the session could not be opened (connection refused);
* ``SENT <n>`` after the ``--put`` payloads were put on every key;
* ``PUT <line>`` for each line read on stdin, put on every key.
The process runs until its stdin is closed. The ``SecurityPeer`` class drives it from a test.
"""

from __future__ import annotations

import argparse
import os
import queue
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

REPO_ROOT = Path(__file__).resolve().parents[2]


def _config(args: argparse.Namespace) -> Any:
    from services.security import (
        AccessPolicy,
        access_control_overrides,
        router_config,
        tls_overrides,
        usrpwd_overrides,
    )
    from services.transport import ZenohConfig

    policy = None
    if args.policy:
        policy = AccessPolicy.model_validate_json(Path(args.policy).read_text())
    if args.role == "router" and args.certs:
        return router_config(args.certs, args.listen, policy=policy, prefix=args.prefix)
    overrides: dict[str, Any] = {}
    if args.certs or args.ca:
        ident = Path(args.certs or ".") / (args.identity or "")
        cert = None if args.no_cert else ident / "cert.pem"
        key = None if args.no_cert else ident / "key.pem"
        ca = args.ca or Path(args.certs) / "ca.pem"
        overrides.update(tls_overrides(ca, cert, key, mtls=not args.no_mtls))
    if args.user is not None:
        overrides.update(usrpwd_overrides(args.user, args.password))
    if args.dictionary:
        overrides.update(usrpwd_overrides(dictionary_file=args.dictionary))
    if policy is not None:
        overrides.update(access_control_overrides(policy, prefix=args.prefix))
    mode = "router" if args.role == "router" else args.mode
    return ZenohConfig(
        mode=mode,
        listen=args.listen if mode != "client" else None,
        connect=args.connect,
        prefix=args.prefix,
        json5_overrides=overrides,
    )


def _say(*words: object) -> None:
    print(*words, flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("role", choices=["router", "publish"])
    parser.add_argument("--prefix", required=True)
    parser.add_argument("--listen", action="append", default=[])
    parser.add_argument("--connect", action="append", default=[])
    parser.add_argument("--mode", choices=["client", "peer"], default="client")
    parser.add_argument("--certs")
    parser.add_argument("--identity")
    parser.add_argument("--ca")
    parser.add_argument("--no-cert", action="store_true")
    parser.add_argument("--no-mtls", action="store_true")
    parser.add_argument("--user")
    parser.add_argument("--password")
    parser.add_argument("--dictionary")
    parser.add_argument("--policy")
    parser.add_argument("--key", action="append", default=[])
    parser.add_argument("--put", action="append", default=[])
    parser.add_argument("--presence", action="append", default=[], help="side/service")
    parser.add_argument("--match-timeout", type=float, default=5.0)
    args = parser.parse_args(argv)

    import zenoh

    from services.transport import Transport

    transport = Transport(_config(args))
    try:
        transport.open()
    except zenoh.ZError as exc:
        _say("REFUSED", str(exc).splitlines()[0] if str(exc) else repr(exc))
        return 3
    with transport:
        pubs = []
        for rel in args.key:
            side, stream = rel.split("/", 1)
            pubs.append(transport.publisher(transport.key(side, stream)))
        tokens = []  # keep them: a dropped token is undeclared
        for name in args.presence:
            side, service = name.split("/", 1)
            tokens.append(transport.declare_presence(side, service))
        matched = [f"{p.key}:{p.wait_matched(args.match_timeout)}" for p in pubs]
        _say("READY", transport.zid, "matched=" + ",".join(matched))
        for text in args.put:
            for pub in pubs:
                pub.put(text.encode())
        if args.put:
            _say("SENT", len(args.put))
        for line in sys.stdin:
            text = line.strip()
            for pub in pubs:
                pub.put(text.encode())
            _say("PUT", text)
    return 0


class SecurityPeer:
    """This script in a child process; ``expect(word)`` reads its status lines."""

    def __init__(self, *args: str) -> None:
        env = dict(os.environ, PYTHONPATH=str(REPO_ROOT))
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__)), *args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=env,
            text=True,
        )
        self.lines: list[str] = []
        self._queue: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        for line in self.proc.stdout:
            self._queue.put(line.rstrip("\n"))
        self._queue.put(None)  # end of output

    def readline(self, timeout: float) -> str | None:
        """The next stdout line, or None on timeout / end of output."""
        try:
            line = self._queue.get(timeout=timeout)
        except queue.Empty:
            return None
        if line is None:
            self._queue.put(None)  # keep reporting the end
            return None
        self.lines.append(line)
        return line

    def expect(self, *words: str, timeout: float) -> str:
        """Read lines until one starts with one of ``words``; AssertionError otherwise."""
        while True:
            line = self.readline(timeout)
            if line is None:
                raise AssertionError(f"no {words} line; {self.diagnostics()}")
            if line.split(" ", 1)[0] in words:
                return line

    def send(self, text: str) -> None:
        self.proc.stdin.write(text + "\n")
        self.proc.stdin.flush()

    def diagnostics(self) -> str:
        code = self.proc.poll()
        state = "running" if code is None else f"exited {code}: {self.proc.stderr.read()[-2000:]}"
        return f"peer {state}; stdout so far {self.lines}"

    def close(self, timeout: float = 20.0) -> int | None:
        """Close stdin (clean exit), kill if it does not go; returns the exit code."""
        if self.proc.poll() is None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=timeout)
            except (subprocess.TimeoutExpired, BrokenPipeError):
                self.proc.kill()
                self.proc.wait(timeout=timeout)
        for stream in (self.proc.stdin, self.proc.stderr):
            if stream is not None and not stream.closed:
                stream.close()
        return self.proc.returncode


if __name__ == "__main__":
    sys.exit(main())
