"""The wire protocol: message schemas, their compact binary encoding, the receive-side filter.

Beside ``teleop_core``, not in it: the protocol is no part of the paper's mathematics.
Imports numpy, pydantic and ``teleop_core`` only (no Zenoh); ``teleop_core`` never imports it.
See docs/protocol.md for the byte layouts, key expressions, versioning and validation rules.

- :mod:`~teleop_wire.header`: the header fields (:class:`MessageBase`), the one-byte enums.
- :mod:`~teleop_wire.schemas`: :class:`JointState`, :class:`TorqueCommand`,
  :class:`PeerPose` (packed binary, hot path); :mod:`~teleop_wire.reports`: :class:`Status`,
  :class:`LoopStats`, :class:`SiteClock`, :class:`EStop`, :class:`EStopState` (binary
  header + JSON body, low rate). ``state`` fields are the safety machine's
  :class:`~teleop_core.safety.states.SafetyState` (re-exported here).
- :mod:`~teleop_wire.codec`: :func:`encode`, :func:`decode` (raises only
  :class:`DecodeError`); :mod:`~teleop_wire.binary`: the byte layouts and the hot-path bodies.
- :mod:`~teleop_wire.checks`: rejection reasons, exceptions, sanity bounds, value checks.
- Receiving: :class:`~teleop_wire.filter.StreamFilter`; :mod:`~teleop_wire.receive`:
  :class:`RejectionCounters`, :func:`receive`.
"""

from teleop_core.safety.states import SafetyState
from teleop_wire.checks import (
    DECODE_REASONS,
    DEFAULT_LIMITS,
    FILTER_REASONS,
    REASONS,
    DecodeError,
    MessageValueError,
    SanityLimits,
    reason_of,
)
from teleop_wire.codec import MESSAGE_TYPES, decode, encode
from teleop_wire.filter import FilterResult, StreamFilter
from teleop_wire.header import (
    SCHEMA_VERSION,
    SUPPORTED_VERSIONS,
    JointStateFlags,
    MessageBase,
    PeerCommand,
    TorqueMode,
)
from teleop_wire.receive import RejectionCounters, receive
from teleop_wire.reports import EStop, EStopState, LoopStats, SiteClock, Status
from teleop_wire.schemas import JointState, PeerPose, TorqueCommand

__all__ = [
    "DECODE_REASONS",
    "DEFAULT_LIMITS",
    "FILTER_REASONS",
    "MESSAGE_TYPES",
    "REASONS",
    "SCHEMA_VERSION",
    "SUPPORTED_VERSIONS",
    "DecodeError",
    "EStop",
    "EStopState",
    "FilterResult",
    "JointState",
    "JointStateFlags",
    "LoopStats",
    "MessageBase",
    "MessageValueError",
    "PeerCommand",
    "PeerPose",
    "RejectionCounters",
    "SafetyState",
    "SanityLimits",
    "SiteClock",
    "Status",
    "StreamFilter",
    "TorqueCommand",
    "TorqueMode",
    "decode",
    "encode",
    "reason_of",
    "receive",
]
