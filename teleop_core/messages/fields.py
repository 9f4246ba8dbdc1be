"""Field types shared by the message schemas: float64 vectors and the sender id.

Vectors are stored as read-only little-endian float64 numpy arrays (``dtype('<f8')``), so
that the codec can write them with ``tobytes`` and the decoder can hand out views of the
received buffer. Shape is checked here; finiteness and bounds are checked by the message's
own validator (see :mod:`teleop_core.messages.checks`), which the decoder shares.
"""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from pydantic import AfterValidator, GetCoreSchemaHandler
from pydantic_core import core_schema

from teleop_core.messages.errors import MessageValueError

__all__ = [
    "F8",
    "MAX_SENDER_ID_BYTES",
    "FloatVector",
    "SenderId",
    "Vector3",
    "Vector4",
    "Vector6",
    "check_sender_id",
]

#: The wire dtype of every float array.
F8 = np.dtype("<f8")
#: Longest sender id, in UTF-8 bytes.
MAX_SENDER_ID_BYTES = 32


class _Float64Vector:
    """pydantic annotation: a 1-D float64 vector, optionally of a fixed length."""

    def __init__(self, length: int | None = None) -> None:
        self.length = length

    def __get_pydantic_core_schema__(self, source: Any, handler: GetCoreSchemaHandler):
        return core_schema.no_info_plain_validator_function(
            self.validate,
            serialization=core_schema.plain_serializer_function_ser_schema(
                _to_list, when_used="json"
            ),
        )

    def validate(self, value: Any) -> np.ndarray:
        if isinstance(value, str | bytes):
            raise ValueError("expected a sequence of numbers, got a string")
        try:
            arr = np.array(value, dtype=F8, copy=True)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"not a numeric vector ({exc})") from None
        if arr.ndim != 1:
            raise ValueError(f"expected a 1-D vector, got shape {arr.shape}")
        if self.length is not None and arr.shape[0] != self.length:
            raise ValueError(f"expected length {self.length}, got {arr.shape[0]}")
        arr.flags.writeable = False
        return arr


def _to_list(arr: np.ndarray) -> list[float]:
    return np.asarray(arr, dtype=np.float64).tolist()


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


#: A float64 vector of any length (dof-sized arrays; the model checks the length).
FloatVector = Annotated[np.ndarray, _Float64Vector()]
Vector3 = Annotated[np.ndarray, _Float64Vector(3)]
Vector4 = Annotated[np.ndarray, _Float64Vector(4)]
Vector6 = Annotated[np.ndarray, _Float64Vector(6)]
SenderId = Annotated[str, AfterValidator(check_sender_id)]
