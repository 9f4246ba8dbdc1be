"""Transport security: certificates, access-control policy, TLS and user/password settings.

See docs/security.md. Nothing here touches a Zenoh session: it produces files (certificates,
password dictionaries) and ``ZenohConfig`` objects / ``json5_overrides`` for
:mod:`services.transport`.
"""

from services.security.acl import access_control_overrides, access_control_section
from services.security.certs import (
    DEFAULT_IDENTITIES,
    CertPaths,
    IdentityPaths,
    add_identities,
    identity_paths,
    init_certs,
    load_certificate,
)
from services.security.defaults import DEFAULT_GRANTS, default_policy
from services.security.policy import AccessPolicy, Grant, Permissions, Subject
from services.security.tls import (
    router_config,
    secure_client_config,
    tls_endpoint,
    tls_identity_overrides,
    tls_overrides,
    usrpwd_overrides,
    write_dictionary,
)

__all__ = [
    "DEFAULT_GRANTS",
    "DEFAULT_IDENTITIES",
    "AccessPolicy",
    "CertPaths",
    "Grant",
    "IdentityPaths",
    "Permissions",
    "Subject",
    "access_control_overrides",
    "access_control_section",
    "add_identities",
    "default_policy",
    "identity_paths",
    "init_certs",
    "load_certificate",
    "router_config",
    "secure_client_config",
    "tls_endpoint",
    "tls_identity_overrides",
    "tls_overrides",
    "usrpwd_overrides",
    "write_dictionary",
]
