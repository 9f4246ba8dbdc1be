"""The header every message carries, the base class of all message schemas, and the enums.

Header fields (DESIGN "One control tick"): ``schema_version``, ``sender_id``, ``seq``
(monotonic per stream, starting at 1 so that 0 can mean "none" in echoes), ``tick`` (the
sim/control tick, >= 0) and ``stamp_ns`` (the sender's ``time.monotonic_ns()``). Their bytes
are laid out in :mod:`teleop_wire.binary` (``HEADER``, ``pack_header``, ``read_header``).

Messages are frozen pydantic models with ``extra="forbid"``. Because some fields are numpy
arrays, equality compares arrays element-wise and the hash covers the header only (equal
messages have equal headers, so this is consistent with ``==``). :func:`construct` builds a
model from already checked fields without re-validation (the decoder's and the hot path's).

The small enumerations carried as single bytes in the hot-path messages are here too. Their
values are part of the protocol (docs/protocol.md §6): never renumber; add new members with
new values and a schema-version bump if old receivers must not see them. The safety states
(``PeerPose.state``, ``Status.state``) are the safety machine's:
:class:`teleop_core.safety.states.SafetyState`.
"""

from __future__ import annotations

import enum
from typing import Annotated, ClassVar, Final, TypeVar

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field

from teleop_wire.checks import MessageValueError

__all__ = [
    "MAX_SENDER_ID_BYTES",
    "MAX_SEQ",
    "MAX_STAMP_NS",
    "MAX_TICK",
    "SCHEMA_VERSION",
    "SUPPORTED_VERSIONS",
    "JointStateFlags",
    "MessageBase",
    "PeerCommand",
    "SenderId",
    "TorqueMode",
    "all_bits",
    "check_sender_id",
    "construct",
]

#: The version this code writes (2: PeerPose carries ``energy_in_j``, the passivity layer).
SCHEMA_VERSION: Final = 2
#: The versions this code reads.
SUPPORTED_VERSIONS: Final = frozenset({2})

MAX_SEQ: Final = 2**64 - 1
MAX_TICK: Final = 2**63 - 1
MAX_STAMP_NS: Final = 2**64 - 1
#: Longest sender id, in UTF-8 bytes.
MAX_SENDER_ID_BYTES = 32


def check_sender_id(value: str) -> str:
    """A sender id is 1..32 UTF-8 bytes of printable characters (no NUL, no control)."""
    try:
        n = len(value.encode("utf-8"))
    except UnicodeEncodeError:
        raise MessageValueError("undecodable", "sender_id is not valid UTF-8") from None
    if not 1 <= n <= MAX_SENDER_ID_BYTES:
        raise MessageValueError(
            "undecodable", f"sender_id must be 1..{MAX_SENDER_ID_BYTES} UTF-8 bytes, got {n}"
        )
    if not value.isprintable():
        raise MessageValueError("undecodable", "sender_id must be printable")
    return value


SenderId = Annotated[str, AfterValidator(check_sender_id)]


def _check_version(value: int) -> int:
    if value not in SUPPORTED_VERSIONS:
        raise MessageValueError("wrong_version", f"unsupported schema_version {value}")
    return value


class MessageBase(BaseModel):
    """Common header fields; subclasses add the body. Not itself a message type."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=False)

    #: Wire type id of the concrete message (docs/protocol.md); set by each subclass.
    TYPE_ID: ClassVar[int] = 0
    #: The body's fields, in wire order; set by each subclass.
    BODY_FIELDS: ClassVar[tuple[str, ...]] = ()

    schema_version: Annotated[int, AfterValidator(_check_version)] = SCHEMA_VERSION
    sender_id: SenderId
    seq: int = Field(ge=1, le=MAX_SEQ)
    tick: int = Field(ge=0, le=MAX_TICK)
    stamp_ns: int = Field(ge=0, le=MAX_STAMP_NS)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        mine, theirs = self.__dict__, other.__dict__
        if mine.keys() != theirs.keys():
            return False
        for key, value in mine.items():
            other_value = theirs[key]
            if isinstance(value, np.ndarray) or isinstance(other_value, np.ndarray):
                if not np.array_equal(value, other_value):
                    return False
            elif value != other_value:
                return False
        return True

    def __hash__(self) -> int:
        return hash((type(self), self.sender_id, self.seq, self.tick, self.stamp_ns))


_set = object.__setattr__


M = TypeVar("M", bound=MessageBase)


def construct(cls: type[M], fields: dict) -> M:
    """``cls.model_construct(**fields)`` for a complete, already checked ``fields`` dict.

    The fast equivalent of ``Model.model_construct(**fields)`` with every field given: the
    decoder has already checked every value with the schema's own checks, so pydantic
    validation would only repeat them (and costs several microseconds). ``fields`` must hold
    every field of ``cls`` in declaration order.
    """
    msg = cls.__new__(cls)
    _set(msg, "__dict__", fields)
    _set(msg, "__pydantic_fields_set__", set(fields))
    _set(msg, "__pydantic_extra__", None)
    _set(msg, "__pydantic_private__", None)
    return msg


class TorqueMode(enum.IntEnum):
    """What the hardware does with a :class:`~teleop_wire.schemas.TorqueCommand`.

    Zero is deliberately not a mode, so that a zero-filled body is never a valid command.

    - ``TORQUE``: apply ``tau`` (already limited by the controller).
    - ``DAMP``: ignore ``tau``; apply the hardware's own joint damping only (a soft brake,
      used by HOLD and FADE when the controller cannot compute a torque).
    - ``ESTOP``: ignore ``tau``; zero torque plus joint damping, latched by the hardware
      until it is restarted or explicitly reset.
    - ``IMPEDANCE``: apply ``tau`` held with the law's linearisation (``impedance``):
      ``tau − K_q (q − q_ref) − D_q (q̇ − q̇_ref)`` against the hardware's own state
      (teleop_core.control.joint_impedance).
    """

    TORQUE = 1
    DAMP = 2
    ESTOP = 3
    IMPEDANCE = 4


class JointStateFlags(enum.IntFlag):
    """Bits of ``JointState.flags``; bits not listed here must be zero."""

    NONE = 0
    #: The wrist force/torque sensor is present and ``wrench`` holds a valid reading.
    WRENCH_VALID = 1
    #: At least one joint is at (or beyond) its position limit.
    AT_JOINT_LIMIT = 2
    #: The hardware reports a fault (driver error, lost encoder); do not trust ``q``.
    FAULT = 4
    #: The operator holds the master device's clutch button (master site only).
    CLUTCH = 8
    #: The hardware's emergency stop is latched: it applies its own safe command and
    #: ignores every torque command until the stop is cleared (services/procs/estop.py).
    ESTOP = 16


class PeerCommand(enum.IntFlag):
    """Command bits of ``PeerPose.command``: requests from one side to the other."""

    NONE = 0
    #: The operator asks to (re-)engage the coupling.
    ENGAGE_REQUEST = 1
    #: The operator holds the clutch: coupling suspended, workspace to be re-indexed.
    CLUTCH = 2
    #: The sender requests an emergency stop of both sides.
    ESTOP_REQUEST = 4


def all_bits(flag_type: type[enum.IntFlag]) -> int:
    """The OR of every defined bit of ``flag_type``."""
    bits = 0
    for member in flag_type:
        bits |= int(member)
    return bits
