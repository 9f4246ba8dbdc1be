"""The names of a cell's services, the side each belongs to, and the rule for a name that
is part of a key expression (``validate_chunks``).

A leaf: it imports nothing of the project, so the configuration (``run.cpu_affinity``), the
fault models (an impairment names the services it applies to), the key expressions and the
processes all read the same names without importing each other (docs/architecture.md, "Layers").
"""

from __future__ import annotations

import re

__all__ = ["EXTRA_SERVICES", "SERVICES", "SIDE_OF", "validate_chunks"]

#: The four services of the control loops.
SERVICES = ("master-hw", "master", "slave", "slave-hw")
#: Services that are not part of the control loops.
EXTRA_SERVICES = ("recorder",)
SIDE_OF = {
    "master-hw": "master", "master": "master", "slave": "slave", "slave-hw": "slave",
    "recorder": "system",
}

# A chunk is non-empty and free of Zenoh's special characters ('*', '$', '#', '?') and '/'.
_CHUNK = re.compile(r"^[^/*$#?\s]+$")


def validate_chunks(name: str, value: str, *, single: bool = False) -> str:
    """Return ``value`` if it is a valid literal key part; raise ``ValueError`` naming ``name``.

    ``single`` forbids '/', i.e. requires exactly one chunk (cells, sides, service names).
    """
    if not isinstance(value, str) or not value:
        raise ValueError(f"{name}: must be a non-empty string, got {value!r}")
    chunks = [value] if single else value.split("/")
    if single and "/" in value:
        raise ValueError(f"{name}: must not contain '/', got {value!r}")
    for chunk in chunks:
        if not _CHUNK.match(chunk):
            raise ValueError(
                f"{name}: {value!r} has an empty chunk or one of '/', '*', '$', '#', '?', "
                "whitespace"
            )
    return value
