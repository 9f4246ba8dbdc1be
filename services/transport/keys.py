"""Key expressions: ``<prefix>/<cell>/<side>/<stream>``, built and parsed in one place.

The prefix defaults to ``teleop`` (DESIGN.md: ``teleop/<cell>/<side>/<stream>``) and is
configurable so that tests use a unique prefix (``test-<uuid>``) and two runs that share a
Zenoh network never talk to each other. A cell is one master/slave pair; many cells can share
one network. Streams may have several chunks (``hw/joint_state``); presence tokens live at
``<prefix>/<cell>/<side>/presence/<service>``.
"""

from __future__ import annotations

from dataclasses import dataclass

from teleop_config.names import validate_chunks

__all__ = [
    "PRESENCE",
    "SIDES",
    "STREAMS",
    "KeySpace",
    "StreamKey",
    "build_key",
    "parse_key",
]

#: The sides of a cell (DESIGN.md, key expressions).
SIDES: frozenset[str] = frozenset({"master", "slave", "operator", "system"})

#: Well-known streams. Others are allowed (any valid chunks), with the default QoS.
JOINT_STATE = "hw/joint_state"
TORQUE_CMD = "hw/torque_cmd"
POSE = "pose"
STATUS = "status"
TELEMETRY = "telemetry"
CLOCK = "clock"
#: ``operator/estop``: the stop button; ``<side>/estop``: each hardware's latch report.
ESTOP = "estop"
STREAMS: frozenset[str] = frozenset({JOINT_STATE, TORQUE_CMD, POSE, STATUS, TELEMETRY, CLOCK,
                                     ESTOP})

#: First chunk of the stream part of presence (liveliness) keys.
PRESENCE = "presence"

def _validate_side(side: str) -> str:
    if side not in SIDES:
        raise ValueError(f"side: must be one of {sorted(SIDES)}, got {side!r}")
    return side


@dataclass(frozen=True)
class StreamKey:
    """One concrete key ``<prefix>/<cell>/<side>/<stream>``; ``str(key)`` gives the expression."""

    prefix: str
    cell: str
    side: str
    stream: str

    def __post_init__(self) -> None:
        validate_chunks("prefix", self.prefix)
        validate_chunks("cell", self.cell, single=True)
        _validate_side(self.side)
        validate_chunks("stream", self.stream)

    @property
    def expr(self) -> str:
        """The key expression string."""
        return f"{self.prefix}/{self.cell}/{self.side}/{self.stream}"

    @property
    def is_presence(self) -> bool:
        """True for a liveliness key ``.../<side>/presence/<service>``."""
        return self.stream.startswith(PRESENCE + "/")

    def __str__(self) -> str:
        return self.expr


def build_key(side: str, stream: str, *, cell: str = "cell0", prefix: str = "teleop") -> str:
    """``<prefix>/<cell>/<side>/<stream>`` after validating every part."""
    return StreamKey(prefix, cell, side, stream).expr


def parse_key(key: str, *, prefix: str = "teleop") -> StreamKey:
    """Split a concrete key under ``prefix`` into a :class:`StreamKey`.

    Raises ``ValueError`` naming ``key`` if it is not under the prefix or is malformed.
    """
    head = prefix + "/"
    if not isinstance(key, str) or not key.startswith(head):
        raise ValueError(f"key: {key!r} is not under prefix {prefix!r}")
    parts = key[len(head) :].split("/", 2)
    if len(parts) != 3:
        raise ValueError(f"key: {key!r} is not <prefix>/<cell>/<side>/<stream>")
    cell, side, stream = parts
    try:
        return StreamKey(prefix, cell, side, stream)
    except ValueError as exc:
        raise ValueError(f"key: {key!r}: {exc}") from None


@dataclass(frozen=True)
class KeySpace:
    """The keys of one cell under one prefix: a builder bound to (prefix, cell)."""

    prefix: str = "teleop"
    cell: str = "cell0"

    def __post_init__(self) -> None:
        validate_chunks("prefix", self.prefix)
        validate_chunks("cell", self.cell, single=True)

    def key(self, side: str, stream: str) -> StreamKey:
        """The key of ``stream`` on ``side`` in this cell."""
        return StreamKey(self.prefix, self.cell, side, stream)

    def presence_key(self, side: str, service: str) -> StreamKey:
        """The liveliness key of ``service`` on ``side``."""
        validate_chunks("service", service, single=True)
        return self.key(side, f"{PRESENCE}/{service}")

    @property
    def presence_pattern(self) -> str:
        """Key expression matching every presence token of this cell."""
        return f"{self.prefix}/{self.cell}/*/{PRESENCE}/*"

    @property
    def cell_pattern(self) -> str:
        """Key expression matching every key of this cell (for recorders)."""
        return f"{self.prefix}/{self.cell}/**"

    def parse(self, key: str) -> StreamKey:
        """Parse a key of this key space; raise ``ValueError`` if it belongs to another cell."""
        parsed = parse_key(key, prefix=self.prefix)
        if parsed.cell != self.cell:
            raise ValueError(f"key: {key!r} belongs to cell {parsed.cell!r}, not {self.cell!r}")
        return parsed

    def owns(self, expr: str) -> bool:
        """True if the (possibly wildcard) expression ``expr`` lies under this prefix."""
        return isinstance(expr, str) and expr.startswith(self.prefix + "/")
