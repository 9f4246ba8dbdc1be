"""Why a message was rejected: the fixed set of machine-readable reasons, and the exceptions.

Two kinds of rejection exist. *Decode* reasons say the bytes are not an acceptable message
(:class:`DecodeError`); *filter* reasons say a well-formed message is not wanted now
(:class:`~teleop_core.messages.filter.StreamFilter`). Both are counted in the same
:class:`~teleop_core.messages.counters.RejectionCounters`, so the reason strings are one set.
"""

from __future__ import annotations

from typing import Final

__all__ = [
    "DECODE_REASONS",
    "FILTER_REASONS",
    "REASONS",
    "DecodeError",
    "MessageValueError",
    "reason_of",
]

#: Reasons a buffer fails to decode (see docs/protocol.md, "Validation").
DECODE_REASONS: Final = ("undecodable", "wrong_version", "wrong_type", "non_finite", "out_of_range")
#: Reasons a decoded message is dropped by a stream filter.
FILTER_REASONS: Final = ("duplicate", "out_of_order", "stale", "wrong_sender")
#: Every reason, in the order snapshots list them.
REASONS: Final = DECODE_REASONS + FILTER_REASONS


class DecodeError(ValueError):
    """The bytes are not a valid message; ``reason`` is one of :data:`DECODE_REASONS`."""

    __slots__ = ("reason",)

    def __init__(self, reason: str, detail: str = "") -> None:
        if reason not in DECODE_REASONS:
            raise ValueError(f"unknown decode reason {reason!r}")
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


class MessageValueError(ValueError):
    """A field value breaks a schema rule; raised inside pydantic validators and the codec.

    Carries the same ``reason`` the decoder reports, so that a value is rejected for the same
    reason whether it arrives through the constructor or through :func:`decode`.
    """

    def __init__(self, reason: str, detail: str) -> None:
        if reason not in DECODE_REASONS:
            raise ValueError(f"unknown decode reason {reason!r}")
        super().__init__(detail)
        self.reason = reason


#: pydantic error types that mean "a value outside its allowed range".
_RANGE_ERRORS: Final = frozenset(
    {
        "greater_than",
        "greater_than_equal",
        "less_than",
        "less_than_equal",
        "enum",
        "too_long",
        "too_short",
        "string_too_long",
        "string_too_short",
    }
)


def reason_of(exc: Exception) -> str:
    """Map an exception raised while validating a message to a decode reason.

    ``DecodeError``/``MessageValueError`` carry their own reason. A pydantic
    ``ValidationError`` is mapped through its first error: a wrapped ``MessageValueError``
    gives its reason, bounds and enum errors give ``"out_of_range"``, a non-finite float
    ``"non_finite"``, anything else (missing or extra keys, wrong types) ``"undecodable"``.
    """
    reason = getattr(exc, "reason", None)
    if reason in DECODE_REASONS:
        return reason
    errors = getattr(exc, "errors", None)
    if not callable(errors):
        return "undecodable"
    try:
        first = errors()[0]
    except Exception:
        return "undecodable"
    inner = (first.get("ctx") or {}).get("error")
    if isinstance(inner, MessageValueError):
        return inner.reason
    if first.get("type") == "finite_number":
        return "non_finite"
    if first.get("type") in _RANGE_ERRORS:
        return "out_of_range"
    return "undecodable"
