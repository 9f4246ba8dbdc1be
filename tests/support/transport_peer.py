"""A Transport peer run as a separate OS process by tests/services/test_transport.py.

It connects to (or listens on) the given endpoint with multicast scouting off, under the given
key prefix, and echoes every payload received on ``master/pose`` back on ``slave/pose``
(so the echo uses the control QoS preset). Once its subscriber is declared it declares the
presence token ``slave/<service>`` (so a watcher seeing the token knows the echo is ready)
and prints ``READY``. It runs until its stdin is closed (clean exit: token undeclared) or it
is killed.

    python tests/support/transport_peer.py --prefix test-xyz --connect tcp/127.0.0.1:7447
"""

from __future__ import annotations

import argparse
import sys

from services.transport import Transport, ZenohConfig


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--prefix", required=True)
    parser.add_argument("--cell", default="cell0")
    parser.add_argument("--connect", action="append", default=[])
    parser.add_argument("--listen", action="append", default=None)
    parser.add_argument("--service", default="echo")
    args = parser.parse_args(argv)
    config = ZenohConfig(
        prefix=args.prefix, cell=args.cell, connect=args.connect, listen=args.listen
    )
    with Transport(config) as transport:
        pong = transport.publisher(transport.key("slave", "pose"))
        subscription = transport.subscribe(transport.key("master", "pose"), pong.put)
        token = transport.declare_presence("slave", args.service)
        print("READY", transport.zid, flush=True)
        sys.stdin.read()  # until the parent closes our stdin
        token.undeclare()
        subscription.undeclare()
    return 0


if __name__ == "__main__":
    sys.exit(main())
