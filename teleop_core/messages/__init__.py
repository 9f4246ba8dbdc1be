"""Message schemas, their compact binary encoding and the receive-side filter.

Pure: numpy, pydantic and the standard library only (no Zenoh). See docs/protocol.md for the
byte layouts, key expressions, versioning and validation rules.

- Schemas: :class:`JointState`, :class:`TorqueCommand`, :class:`PeerPose` (packed binary,
  hot path) and :class:`Status`, :class:`LoopStats`, :class:`SiteClock`, :class:`EStop`,
  :class:`EStopState` (binary header + JSON body, low rate).
- Codec: :func:`encode`, :func:`decode` (raises only :class:`DecodeError`).
- Receiving: :class:`StreamFilter`, :class:`RejectionCounters`, :func:`receive`.
"""

from teleop_core.messages.codec import MESSAGE_TYPES, decode, encode
from teleop_core.messages.counters import RejectionCounters
from teleop_core.messages.errors import (
    DECODE_REASONS,
    FILTER_REASONS,
    REASONS,
    DecodeError,
    MessageValueError,
    reason_of,
)
from teleop_core.messages.estop import EStop, EStopState
from teleop_core.messages.filter import FilterResult, StreamFilter
from teleop_core.messages.header import SCHEMA_VERSION, SUPPORTED_VERSIONS, MessageBase
from teleop_core.messages.limits import DEFAULT_LIMITS, SanityLimits
from teleop_core.messages.receive import receive
from teleop_core.messages.reports import LoopStats, SiteClock, Status
from teleop_core.messages.safety_state import SafetyState
from teleop_core.messages.schemas import JointState, PeerPose, TorqueCommand
from teleop_core.messages.wire_enums import JointStateFlags, PeerCommand, TorqueMode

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
