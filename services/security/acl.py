"""An :class:`~services.security.policy.AccessPolicy` as Zenoh 1.x's ``access_control`` section.

Verified on zenoh 1.10 by running (tests/services/test_security_processes.py and docs/security.md):

* On a router, ``ingress`` is what arrives from the remote subject, ``egress`` what the router
  sends to it. Publishing therefore needs ``put`` on ingress; subscribing needs
  ``declare_subscriber`` on ingress **and** ``put`` on egress (or nothing is delivered).
* A publisher only sends when it knows of a matching subscriber: the router must forward the
  subscriber declarations to it (``declare_subscriber`` on egress). The forwarded declaration
  keeps the subscriber's own expression (a recorder's ``<prefix>/<cell>/**``), and a rule only
  applies when its expression *includes* the message's, so that rule covers the whole cell.
  Every granted subject gets it: it discloses which keys are subscribed, nothing more, and it
  makes an unauthorised publisher actually send, so that the router's ingress ``put`` check
  (not the client's own filtering, which a hostile client would skip) is what stops it.
* Presence: declaring a token is ``liveliness_token`` on ingress; watching is
  ``declare_liveliness_subscriber`` on ingress plus ``liveliness_token`` on egress. The
  history of a liveliness subscriber needed no ``liveliness_query``/``reply``.
* ``default_permission: "deny"`` drops everything no rule allows; explicit deny beats allow.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from services.security.policy import AccessPolicy, Permissions, Subject
from services.transport.keys import PRESENCE
from teleop_config.names import validate_chunks

__all__ = ["access_control_overrides", "access_control_section"]

SEE_SUBSCRIBERS = "cell-subscriber-declarations"
WATCH_DECLARE = "presence-watch-declare"
WATCH_DELIVER = "presence-watch-deliver"


def _absolute(prefix: str, cells: Sequence[str], exprs: Iterable[str]) -> list[str]:
    return [f"{prefix}/{cell}/{expr}" for cell in cells for expr in exprs]


def _rule(rule_id: str, messages: list[str], flow: str, keys: list[str]) -> dict[str, Any]:
    return {
        "id": rule_id,
        "permission": "allow",
        "flows": [flow],
        "messages": messages,
        "key_exprs": keys,
    }


def _subject(name: str, subject: Subject) -> dict[str, Any]:
    out: dict[str, Any] = {"id": name}
    for field in ("cert_common_names", "usernames", "interfaces", "link_protocols"):
        values = getattr(subject, field)
        if values:  # an omitted list is a wildcard in Zenoh
            out[field] = list(values)
    return out


def _subject_rules(
    name: str, perms: Permissions, prefix: str, cells: Sequence[str]
) -> list[dict[str, Any]]:
    rules = []
    if perms.publish:
        keys = _absolute(prefix, cells, perms.publish)
        rules.append(_rule(f"{name}/publish", ["put"], "ingress", keys))
    if perms.subscribe:
        keys = _absolute(prefix, cells, perms.subscribe)
        rules.append(_rule(f"{name}/subscribe", ["declare_subscriber"], "ingress", keys))
        rules.append(_rule(f"{name}/deliver", ["put"], "egress", keys))
    if perms.liveliness:
        keys = _absolute(prefix, cells, perms.liveliness)
        rules.append(_rule(f"{name}/liveliness", ["liveliness_token"], "ingress", keys))
    return rules


def access_control_section(
    policy: AccessPolicy, *, prefix: str = "teleop", cells: Sequence[str] = ("cell0",)
) -> dict[str, Any]:
    """The ``access_control`` object for the router's config (enabled, default deny).

    Subjects with no grant are still listed (so they are recognised) and get no rule.
    """
    validate_chunks("prefix", prefix)
    if isinstance(cells, str) or not cells:
        raise ValueError("cells: a non-empty list of cell names is needed")
    for cell in cells:
        validate_chunks("cell", cell, single=True)
    merged = policy.merged()
    shared = {
        SEE_SUBSCRIBERS: _rule(
            SEE_SUBSCRIBERS, ["declare_subscriber"], "egress", _absolute(prefix, cells, ["**"])
        ),
        WATCH_DECLARE: _rule(
            WATCH_DECLARE,
            ["declare_liveliness_subscriber"],
            "ingress",
            _absolute(prefix, cells, [f"*/{PRESENCE}/**"]),
        ),
        WATCH_DELIVER: _rule(
            WATCH_DELIVER,
            ["liveliness_token"],
            "egress",
            _absolute(prefix, cells, [f"*/{PRESENCE}/**"]),
        ),
    }
    rules: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    used: set[str] = set()
    for name, perms in merged.items():
        own = _subject_rules(name, perms, prefix, cells)
        rules.extend(own)
        ids = [rule["id"] for rule in own]
        if any(grant.subject == name for grant in policy.grants):
            ids.append(SEE_SUBSCRIBERS)
        if perms.watch_presence:
            ids += [WATCH_DECLARE, WATCH_DELIVER]
        if ids:
            used.update(i for i in ids if i in shared)
            policies.append({"id": name, "subjects": [name], "rules": ids})
    rules.extend(shared[i] for i in shared if i in used)
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": [_subject(n, s) for n, s in policy.subjects.items()],
        "policies": policies,
    }


def access_control_overrides(
    policy: AccessPolicy, *, prefix: str = "teleop", cells: Sequence[str] = ("cell0",)
) -> dict[str, Any]:
    """``{"access_control": {...}}`` for ``ZenohConfig.json5_overrides``."""
    return {"access_control": access_control_section(policy, prefix=prefix, cells=cells)}
