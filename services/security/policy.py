"""Access control: who may publish, subscribe and announce presence on which keys of a cell.

An :class:`AccessPolicy` names *subjects* (service identities, recognised by certificate
common name, user name and/or network interface) and *grants* (what one subject may do, as key
expressions relative to ``<prefix>/<cell>/``). Everything not granted is denied. The policy is
turned into Zenoh 1.x's ``access_control`` section by :mod:`services.security.acl`, and is
evaluated in Python by :meth:`AccessPolicy.allows` (the same inclusion rule as Zenoh: a grant
covers a key when the grant's expression *includes* the key; an overlap is not enough).

Validation: unknown subjects named by a grant, key expressions that are not canonical Zenoh
expressions or do not start with a side of the cell (``master``, ``slave``, ``operator``,
``system``) or a wildcard, subjects that would match every connection, and one certificate
name or user name claimed by two subjects are errors naming the offending item. Several grants
for one subject are merged; duplicate and covered expressions are dropped (:meth:`merged`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal

import zenoh
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from services.transport.keys import SIDES
from teleop_config.names import validate_chunks

__all__ = ["AccessPolicy", "Action", "Grant", "Permissions", "Subject", "minimal_cover"]

Action = Literal["publish", "subscribe", "liveliness"]
ACTIONS: tuple[Action, ...] = ("publish", "subscribe", "liveliness")

#: Link protocols Zenoh 1.10 accepts in ``subjects[].link_protocols`` (checked by running).
LinkProtocol = Literal["tcp", "udp", "tls", "quic", "serial", "unixpipe", "unixsock-stream", "ws"]


def relative_key_expr(value: str) -> str:
    """Return ``value`` if it is a canonical key expression under a side (or a wildcard)."""
    if not isinstance(value, str) or not value:
        raise ValueError(f"key expression must be a non-empty string, got {value!r}")
    if value.startswith("/") or value.endswith("/"):
        raise ValueError(f"key expression {value!r} must be relative to <prefix>/<cell>/")
    try:
        canonical = str(zenoh.KeyExpr(value))
    except zenoh.ZError as exc:
        raise ValueError(f"key expression {value!r} is not valid: {exc}") from None
    first = canonical.split("/", 1)[0]
    if first not in SIDES and first not in ("*", "**"):
        raise ValueError(
            f"key expression {value!r} must start with a side {sorted(SIDES)} or a wildcard"
        )
    return canonical


def minimal_cover(exprs: Iterable[str]) -> list[str]:
    """Drop duplicates and expressions included in another one (sorted, stable result)."""
    unique = sorted(set(exprs))
    keys = {e: zenoh.KeyExpr(e) for e in unique}
    return [
        e
        for e in unique
        if not any(o != e and keys[o].includes(keys[e]) for o in unique)
    ]


class Subject(BaseModel):
    """How Zenoh recognises one identity on an incoming link (lists are ORed within, ANDed
    across: Zenoh takes the Cartesian product). An omitted list matches anything."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    cert_common_names: list[str] = Field(default_factory=list)
    usernames: list[str] = Field(default_factory=list)
    interfaces: list[str] = Field(default_factory=list)
    link_protocols: list[LinkProtocol] = Field(default_factory=list)

    @field_validator("cert_common_names", "usernames", "interfaces")
    @classmethod
    def _names(cls, value: list[str]) -> list[str]:
        for name in value:
            if not isinstance(name, str) or not name.strip() or name != name.strip():
                raise ValueError(f"name {name!r} is empty or has surrounding whitespace")
        return list(dict.fromkeys(value))

    @model_validator(mode="after")
    def _authenticates(self) -> Subject:
        if not (self.cert_common_names or self.usernames):
            raise ValueError(
                "a subject needs cert_common_names and/or usernames; interfaces or protocols "
                "alone would match every connection arriving that way"
            )
        return self


class Grant(BaseModel):
    """What one subject may do; expressions are relative to ``<prefix>/<cell>/``."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    subject: str
    publish: list[str] = Field(default_factory=list)
    subscribe: list[str] = Field(default_factory=list)
    liveliness: list[str] = Field(default_factory=list)
    #: May watch the cell's presence tokens (``<side>/presence/<service>``).
    watch_presence: bool = True

    @field_validator("subject")
    @classmethod
    def _subject(cls, value: str) -> str:
        return validate_chunks("subject", value, single=True)

    @field_validator("publish", "subscribe", "liveliness")
    @classmethod
    def _exprs(cls, value: list[str]) -> list[str]:
        return [relative_key_expr(v) for v in value]


@dataclass(frozen=True)
class Permissions:
    """The merged grants of one subject (minimal covers of each list)."""

    publish: tuple[str, ...] = ()
    subscribe: tuple[str, ...] = ()
    liveliness: tuple[str, ...] = ()
    watch_presence: bool = False

    def exprs(self, action: Action) -> tuple[str, ...]:
        return getattr(self, action)


class AccessPolicy(BaseModel):
    """Default deny; ``grants`` open what each subject (identity) may do."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    subjects: dict[str, Subject]
    grants: list[Grant] = Field(default_factory=list)

    @field_validator("subjects")
    @classmethod
    def _subject_names(cls, value: dict[str, Subject]) -> dict[str, Subject]:
        for name in value:
            validate_chunks("subjects", name, single=True)
        for field in ("cert_common_names", "usernames"):
            owner: dict[str, str] = {}
            for name, subject in value.items():
                for item in getattr(subject, field):
                    if item in owner:
                        raise ValueError(
                            f"{field} {item!r} is claimed by subjects {owner[item]!r} and "
                            f"{name!r}: one identity must map to one subject"
                        )
                    owner[item] = name
        return value

    @model_validator(mode="after")
    def _known_subjects(self) -> AccessPolicy:
        for index, grant in enumerate(self.grants):
            if grant.subject not in self.subjects:
                raise ValueError(
                    f"grants[{index}].subject: unknown subject {grant.subject!r} "
                    f"(known: {', '.join(sorted(self.subjects)) or 'none'})"
                )
        return self

    def merged(self) -> dict[str, Permissions]:
        """Per subject (every subject, granted or not), the union of its grants."""
        result: dict[str, Permissions] = {}
        for name in self.subjects:
            mine = [g for g in self.grants if g.subject == name]
            lists = {a: minimal_cover(e for g in mine for e in getattr(g, a)) for a in ACTIONS}
            result[name] = Permissions(
                publish=tuple(lists["publish"]),
                subscribe=tuple(lists["subscribe"]),
                liveliness=tuple(lists["liveliness"]),
                watch_presence=any(g.watch_presence for g in mine),
            )
        return result

    def allows(self, subject: str, action: Action, key: str) -> bool:
        """True if ``subject`` may ``action`` on ``key`` (relative, may be a wildcard)."""
        if subject not in self.subjects:
            raise ValueError(f"subject: unknown subject {subject!r}")
        if action not in ACTIONS:
            raise ValueError(f"action: must be one of {ACTIONS}, got {action!r}")
        wanted = zenoh.KeyExpr(relative_key_expr(key))
        granted = self.merged()[subject].exprs(action)
        return any(zenoh.KeyExpr(expr).includes(wanted) for expr in granted)
