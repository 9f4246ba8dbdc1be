"""The default access policy of one teleoperation cell (docs/security.md, threat model).

Keys are relative to ``<prefix>/<cell>/``. Each control side publishes its own pose, torque
command, status and telemetry and subscribes to the peer's pose, its own hardware's joint
state and the system side; each hardware process publishes its joint state and its own
telemetry (``<side>/telemetry/<side>-hw``) and subscribes to its own torque command, the
other site's joint state (the lockstep clock of services/procs/hw.py; read only) and the
system side; the emergency stop (``operator/estop``) may be pressed and cleared by the
operator's controller (``master``) and the dedicated ``estop`` identity (``teleop estop``),
and is read by both hardware services, which report their latch on ``<side>/estop``; the
recorder only reads; the router may do anything (it is the trusted hub, and
another router is the only remote that would present its certificate).

Presence keys follow ``ServiceRuntime``: ``<side>/presence/<service>`` with the side of
``services.procs.SIDE_OF`` (the recorder is ``system/presence/recorder``).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Literal

from services.security.policy import AccessPolicy, Grant, Subject

__all__ = ["DEFAULT_GRANTS", "Auth", "default_policy"]

Auth = Literal["cert", "usrpwd", "both"]


def _control(side: str, peer: str) -> Grant:
    return Grant(
        subject=side,
        publish=[
            f"{side}/pose",
            f"{side}/hw/torque_cmd",
            f"{side}/status",
            f"{side}/telemetry",
            f"{side}/telemetry/**",
            *(["operator/estop"] if side == "master" else []),
        ],
        subscribe=[f"{peer}/pose", f"{side}/hw/joint_state", "system/**", "*/estop"],
        liveliness=[f"{side}/presence/**"],
    )


def _hardware(side: str, other: str) -> Grant:
    name = f"{side}-hw"
    return Grant(
        subject=name,
        publish=[f"{side}/hw/joint_state", f"{side}/telemetry/{name}", f"{side}/estop"],
        # the other site's joint states are the lockstep clock (services/procs/hw.py)
        subscribe=[f"{side}/hw/torque_cmd", f"{other}/hw/joint_state", "system/**",
                   "operator/estop", f"{other}/estop"],
        liveliness=[f"{side}/presence/{name}"],
    )


#: The grants of the default cell policy, one per identity of certs.DEFAULT_IDENTITIES.
DEFAULT_GRANTS: tuple[Grant, ...] = (
    _control("master", "slave"),
    _control("slave", "master"),
    _hardware("master", "slave"),
    _hardware("slave", "master"),
    Grant(subject="recorder", subscribe=["**"], liveliness=["system/presence/recorder"]),
    # teleop estop: presses and clears, and reads the hardware's acknowledgements
    Grant(subject="estop", publish=["operator/estop"], subscribe=["master/estop",
                                                                   "slave/estop"]),
    Grant(subject="router", publish=["**"], subscribe=["**"], liveliness=["**"]),
)


def _subject(name: str, auth: Auth, interfaces: list[str]) -> Subject:
    cert = [name] if auth in ("cert", "both") else []
    user = [name] if auth in ("usrpwd", "both") else []
    return Subject(cert_common_names=cert, usernames=user, interfaces=interfaces)


def default_policy(
    auth: Auth = "cert",
    *,
    extra_grants: Iterable[Grant] = (),
    interfaces: Iterable[str] = (),
) -> AccessPolicy:
    """The cell policy: identity ``X`` is the certificate CN ``X`` and/or the user name ``X``.

    ``auth="both"`` requires both (Zenoh ANDs the lists of a subject). ``extra_grants`` add
    identities or widen existing ones; a grant for an identity not in the default set adds a
    subject of that name. ``interfaces`` restricts every subject to those local interfaces.
    """
    if auth not in ("cert", "usrpwd", "both"):
        raise ValueError(f"auth: must be 'cert', 'usrpwd' or 'both', got {auth!r}")
    grants = [*DEFAULT_GRANTS, *extra_grants]
    names = list(dict.fromkeys(g.subject for g in grants))
    subjects = {n: _subject(n, auth, list(interfaces)) for n in names}
    return AccessPolicy(subjects=subjects, grants=grants)
