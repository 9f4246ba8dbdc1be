"""A configuration written as TOML that :func:`teleop_config.cell.load_config` reads back.

``teleop config show`` prints this: a file a user can paste, edit and pass to ``--config``.
Sections become tables (``[run]``, ``[control.gains.master]``), lists of sections arrays of
tables (``[[impairments]]``). A field whose value is ``None`` (TOML has no null) is left out
where ``None`` is its default, and written ``"off"`` otherwise (the fields that read
``"off"`` as ``None``); the round trip is checked by tests/core/test_config.py.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

from pydantic import BaseModel

__all__ = ["dumps"]

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def dumps(config: BaseModel) -> str:
    """``config`` (a :class:`~teleop_config.cell.CellConfig`) as TOML text."""
    lines: list[str] = []
    _table(config, [], lines)
    return "\n".join(lines).strip() + "\n"


def _key(name: str) -> str:
    return name if _BARE_KEY.match(name) else json.dumps(name)


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"config value {value!r}: TOML has no non-finite numbers here")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string is JSON's string syntax
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):  # a free-form mapping (json5_overrides): an inline table
        return "{ " + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + " }"
    raise ValueError(f"config value {value!r}: no TOML form")


def _plain(value: Any) -> Any:
    """Enums and other values as their JSON form (what ``model_dump(mode="json")`` gives)."""
    if isinstance(value, BaseModel | list | tuple | dict | str | int | float | bool):
        return value
    return json.loads(json.dumps(value, default=lambda v: getattr(v, "value", str(v))))


def _table(model: BaseModel, path: list[str], lines: list[str]) -> None:
    """Scalars of ``model`` under its header, then its sub-tables."""
    dumped = model.model_dump(mode="json")
    sections: list[tuple[str, Any]] = []
    for name, field in type(model).model_fields.items():
        value = getattr(model, name)
        if isinstance(value, BaseModel) or (
                isinstance(value, list | tuple) and value
                and all(isinstance(v, BaseModel) for v in value)):
            sections.append((name, value))
            continue
        if value is None:
            if field.default is not None:
                lines.append(f"{_key(name)} = \"off\"")
            continue
        if isinstance(value, list | tuple) and not value and field.default_factory is list:
            continue  # an empty list of sections (impairments = [])
        lines.append(f"{_key(name)} = {_value(dumped[name])}")
    for name, value in sections:
        sub = [*path, name]
        if isinstance(value, BaseModel):
            lines.extend(["", f"[{'.'.join(map(_key, sub))}]"])
            _table(value, sub, lines)
        else:
            for item in value:
                lines.extend(["", f"[[{'.'.join(map(_key, sub))}]]"])
                _table(item, sub, lines)
