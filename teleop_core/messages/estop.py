"""The emergency stop on the wire: the operator's button and each hardware's latch.

Both are low-rate JSON-bodied messages (docs/protocol.md, "Emergency stop"):

- :class:`EStop` (type 7) on ``<prefix>/<cell>/operator/estop``: a press (``press`` true)
  or a clear of one latch (``press`` false, ``latch`` the id that hardware reported). A
  clear that names another latch, or none, clears nothing: a replayed old clear can never
  release a newer stop.
- :class:`EStopState` (type 8) on ``<prefix>/<cell>/<side>/estop``: what one hardware
  service holds — latched or not, the id of its latch, whether its arm is at rest, and why
  it refused the last clear. Sent a few times a second and at every change; the peer
  hardware reads it to judge "both sides at rest", ``teleop estop`` reads it as the
  acknowledgement.
"""

from __future__ import annotations

import re
from typing import Annotated, ClassVar, Final

from pydantic import Field, StrictBool, StrictStr, field_validator

from teleop_core.messages.header import MessageBase

__all__ = ["LATCH_ID_CHARS", "EStop", "EStopState"]

#: A latch id: 16 lower-case hex digits (64 random bits), or "" for none.
LATCH_ID_CHARS: Final = 16
_LATCH = re.compile(r"^(|[0-9a-f]{16})$")
MAX_REASON_CHARS: Final = 256
#: The largest joint speed a report carries (rad/s): more is a sensor fault, not a speed.
MAX_REPORTED_SPEED_RAD_PER_S: Final = 1000.0

Reason = Annotated[StrictStr, Field(max_length=MAX_REASON_CHARS)]


def _latch_id(value: str) -> str:
    if not _LATCH.match(value):
        raise ValueError(f"latch: expected {LATCH_ID_CHARS} lower-case hex digits or '', "
                         f"got {value[:40]!r}")
    return value


class EStop(MessageBase):
    """operator → both hardware services: press the stop, or clear one latch."""

    TYPE_ID: ClassVar[int] = 7
    BODY_FIELDS: ClassVar[tuple[str, ...]] = ("press", "latch", "reason")

    #: True: stop (latch). False: clear the latch named by ``latch``.
    press: StrictBool
    #: The latch a clear releases (a hardware's :attr:`EStopState.latch`); "" for a press.
    latch: StrictStr = ""
    #: Why, in words (logged by the hardware).
    reason: Reason = ""

    @field_validator("latch")
    @classmethod
    def _latch(cls, value: str) -> str:
        return _latch_id(value)


class EStopState(MessageBase):
    """One hardware service → anyone: its e-stop latch and whether its arm is at rest."""

    TYPE_ID: ClassVar[int] = 8
    BODY_FIELDS: ClassVar[tuple[str, ...]] = ("latched", "latch", "at_rest", "speed_rad_per_s",
                                              "refused")

    latched: StrictBool
    #: The id of the current latch ("" when not latched): a clear must name it.
    latch: StrictStr = ""
    #: The arm's largest joint speed is below the rest bound (``run.estop_rest_speed_rad_per_s``).
    at_rest: StrictBool
    #: The arm's largest |q̇| at the last tick (rad/s).
    speed_rad_per_s: float = Field(ge=0.0, le=MAX_REPORTED_SPEED_RAD_PER_S,
                                   allow_inf_nan=False)
    #: Why the last clear was refused ("" if none was, or the last one was accepted).
    refused: Reason = ""

    @field_validator("latch")
    @classmethod
    def _latch(cls, value: str) -> str:
        return _latch_id(value)
