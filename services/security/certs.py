"""A private certificate authority and one TLS certificate per service identity.

Layout of a certificate directory (docs/security.md)::

    DIR/ca.pem                  the CA certificate (give it to every service)
    DIR/ca.key                  the CA private key (keep it off the machines; mode 0600)
    DIR/<identity>/cert.pem     the identity's certificate, signed by the CA
    DIR/<identity>/key.pem      the identity's private key (PKCS#8 PEM, mode 0600)

Each identity's certificate has the identity as its subject common name (CN): that is the
name Zenoh's access control matches (``subjects[].cert_common_names``). It also carries the
subject alternative names ``localhost``, ``127.0.0.1`` and ``::1`` (plus any ``hosts`` given)
so that TLS hostname verification passes on loopback, and both TLS usages (server and
client) so that one certificate serves a router that listens and a service that connects.
Keys are ECDSA P-256, which rustls (Zenoh's TLS) accepts.
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import os
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from teleop_config.names import validate_chunks

__all__ = [
    "DEFAULT_IDENTITIES",
    "CertPaths",
    "IdentityPaths",
    "add_identities",
    "identity_paths",
    "init_certs",
    "issue_identity",
    "load_certificate",
]

#: The service identities of one cell (DESIGN.md, processes and sites).
DEFAULT_IDENTITIES: tuple[str, ...] = (
    "master",
    "slave",
    "master-hw",
    "slave-hw",
    "recorder",
    "router",
    "estop",  # teleop estop (services/estop_cli.py)
)

LOOPBACK_NAMES: tuple[str, ...] = ("localhost", "127.0.0.1", "::1")


@dataclass(frozen=True)
class IdentityPaths:
    """Where one identity's certificate and key live."""

    identity: str
    cert: Path
    key: Path


@dataclass(frozen=True)
class CertPaths:
    """What :func:`init_certs` wrote: the CA and one entry per identity."""

    directory: Path
    ca_cert: Path
    ca_key: Path
    identities: dict[str, IdentityPaths]

    def __getitem__(self, identity: str) -> IdentityPaths:
        return self.identities[identity]


def identity_paths(directory: str | os.PathLike[str], identity: str) -> IdentityPaths:
    """The paths of ``identity`` in a certificate directory (whether or not they exist)."""
    base = Path(directory) / identity
    return IdentityPaths(identity, base / "cert.pem", base / "key.pem")


def _validate_identity(identity: str) -> str:
    # An identity is a CN, a directory name and a Zenoh ACL subject: keep it one plain chunk.
    validate_chunks("identity", identity, single=True)
    if identity in (".", "..") or not identity.isprintable():
        raise ValueError(f"identity: {identity!r} is not a usable name")
    return identity


def _validate_ca_name(name: str) -> str:
    # The CA's CN: x509 allows 1-64 characters; printable, so that it shows as written.
    if not isinstance(name, str) or not 1 <= len(name) <= 64 or not name.isprintable():
        raise ValueError(f"ca_name: 1 to 64 printable characters, got {name!r}")
    return name


def _write_private(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as handle:
        handle.write(data)
    os.chmod(path, 0o600)


def _write_public(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)


def _key_pem(key: ec.EllipticCurvePrivateKey) -> bytes:
    return key.private_bytes(
        serialization.Encoding.PEM,
        serialization.PrivateFormat.PKCS8,
        serialization.NoEncryption(),
    )


def _cert_pem(cert: x509.Certificate) -> bytes:
    return cert.public_bytes(serialization.Encoding.PEM)


#: A DNS name of the SAN (RFC 1123 labels, optionally a leading ``*.`` wildcard).
_DNS_LABEL = re.compile(r"^(?!-)[A-Za-z0-9-]{1,63}(?<!-)$")
#: Longest validity: 100 years (a cell's CA is renewed long before; far beyond it the
#: dates leave what x509 can write).
MAX_DAYS = 36_500


def validate_host(host: str) -> str:
    """``host`` if it is an IP address or a DNS name a TLS client can verify; else a
    ``ValueError`` naming it (a name with a space, say, would be written into the SAN and
    match no host)."""
    try:
        ipaddress.ip_address(host)
        return host
    except ValueError:
        pass
    labels = host.split(".")
    if labels and labels[0] == "*":
        labels = labels[1:]
    if (not isinstance(host, str) or not host or len(host) > 253 or not labels
            or not all(_DNS_LABEL.match(label) for label in labels)):
        raise ValueError(f"host: {host!r} is neither an IP address nor a DNS name (letters, "
                         "digits and '-' in dot-separated labels of 1-63 characters)")
    return host


def _san(hosts: Iterable[str]) -> x509.SubjectAlternativeName:
    names: list[x509.GeneralName] = []
    for host in dict.fromkeys(hosts):  # de-duplicated, order kept
        validate_host(host)
        try:
            names.append(x509.IPAddress(ipaddress.ip_address(host)))
        except ValueError:
            names.append(x509.DNSName(host))
    return x509.SubjectAlternativeName(names)


def _validity(days: int) -> tuple[dt.datetime, dt.datetime]:
    if not isinstance(days, int) or isinstance(days, bool) or not 1 <= days <= MAX_DAYS:
        raise ValueError(f"days: must be an integer from 1 to {MAX_DAYS} (100 years), "
                         f"got {days!r}")
    now = dt.datetime.now(dt.UTC)
    return now - dt.timedelta(minutes=5), now + dt.timedelta(days=days)  # 5 min clock skew


def _make_ca(ca_name: str, days: int) -> tuple[ec.EllipticCurvePrivateKey, x509.Certificate]:
    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, ca_name)])
    start, end = _validity(days)
    cert = (
        x509.CertificateBuilder()
        .subject_name(name)
        .issuer_name(name)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(start)
        .not_valid_after(end)
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True, content_commitment=False, key_encipherment=False,
                data_encipherment=False, key_agreement=False, key_cert_sign=True,
                crl_sign=True, encipher_only=False, decipher_only=False,
            ),
            critical=True,
        )
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), False)
        .sign(key, hashes.SHA256())
    )
    return key, cert


def issue_identity(
    directory: str | os.PathLike[str],
    identity: str,
    ca_key: ec.EllipticCurvePrivateKey,
    ca_cert: x509.Certificate,
    *,
    days: int = 365,
    hosts: Iterable[str] = (),
    loopback: bool = True,
) -> IdentityPaths:
    """Create ``DIR/<identity>/{cert,key}.pem``: CN = ``identity``, signed by the CA.

    The SAN lists ``hosts``, plus the loopback names unless ``loopback=False``.
    """
    _validate_identity(identity)
    key = ec.generate_private_key(ec.SECP256R1())
    start, end = _validity(days)
    cert = (
        x509.CertificateBuilder()
        .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, identity)]))
        .issuer_name(ca_cert.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(start)
        .not_valid_after(min(end, ca_cert.not_valid_after_utc))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True, content_commitment=False, key_encipherment=False,
                data_encipherment=False, key_agreement=False, key_cert_sign=False,
                crl_sign=False, encipher_only=False, decipher_only=False,
            ),
            critical=True,
        )
        .add_extension(
            x509.ExtendedKeyUsage(
                [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]
            ),
            critical=False,
        )
        .add_extension(_san([*(LOOPBACK_NAMES if loopback else ()), *hosts]), critical=False)
        .add_extension(
            x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), False
        )
        .sign(ca_key, hashes.SHA256())
    )
    paths = identity_paths(directory, identity)
    _write_private(paths.key, _key_pem(key))
    _write_public(paths.cert, _cert_pem(cert))
    return paths


def load_certificate(path: str | os.PathLike[str]) -> x509.Certificate:
    """Read one PEM certificate."""
    return x509.load_pem_x509_certificate(Path(path).read_bytes())


def _load_ca(directory: Path) -> tuple[ec.EllipticCurvePrivateKey, x509.Certificate]:
    key = serialization.load_pem_private_key((directory / "ca.key").read_bytes(), None)
    if not isinstance(key, ec.EllipticCurvePrivateKey):
        raise ValueError(f"{directory / 'ca.key'}: not an EC private key")
    return key, load_certificate(directory / "ca.pem")


def init_certs(
    directory: str | os.PathLike[str],
    identities: Iterable[str] = DEFAULT_IDENTITIES,
    *,
    ca_name: str = "teleop-ca",
    days: int = 365,
    hosts: Iterable[str] = (),
    force: bool = False,
) -> CertPaths:
    """Create a CA (``DIR/ca.pem``, ``DIR/ca.key``) and a certificate per identity.

    Refuses (``FileExistsError``) if ``DIR/ca.pem`` or ``DIR/ca.key`` exists, unless
    ``force``: a new CA invalidates every certificate signed by the old one. With
    ``force`` the CA and every listed identity are re-created; other files are left alone.
    ``hosts`` adds DNS names / IP addresses to every identity's SAN (e.g. the router's).
    """
    base = Path(directory)
    names = [_validate_identity(name) for name in dict.fromkeys(identities)]
    if not names:
        raise ValueError("identities: at least one identity is needed")
    hosts = [validate_host(h) for h in hosts]
    _validity(days)  # fail before writing anything
    _validate_ca_name(ca_name)
    ca_cert_path, ca_key_path = base / "ca.pem", base / "ca.key"
    existing = [p for p in (ca_cert_path, ca_key_path) if p.exists()]
    if existing and not force:
        raise FileExistsError(
            f"{existing[0]} exists: refusing to replace the CA (every certificate it signed "
            "would stop working); pass force=True (--force) to replace it"
        )
    ca_key, ca_cert = _make_ca(ca_name, days)
    _write_private(ca_key_path, _key_pem(ca_key))
    _write_public(ca_cert_path, _cert_pem(ca_cert))
    issued = {
        name: issue_identity(base, name, ca_key, ca_cert, days=days, hosts=hosts)
        for name in names
    }
    return CertPaths(base, ca_cert_path, ca_key_path, issued)


def add_identities(
    directory: str | os.PathLike[str],
    identities: Iterable[str],
    *,
    days: int = 365,
    hosts: Iterable[str] = (),
) -> dict[str, IdentityPaths]:
    """Issue more identities from the CA already in ``DIR`` (needs ``DIR/ca.key``)."""
    base = Path(directory)
    hosts = [validate_host(h) for h in hosts]
    names = [_validate_identity(name) for name in identities]
    _validity(days)
    ca_key, ca_cert = _load_ca(base)
    return {
        name: issue_identity(base, name, ca_key, ca_cert, days=days, hosts=list(hosts))
        for name in dict.fromkeys(names)
    }
