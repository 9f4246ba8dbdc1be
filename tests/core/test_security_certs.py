"""services.security.certs and the ``certs`` CLI: names, validity, signatures, file layout."""

from __future__ import annotations

import datetime as dt
import ipaddress
import stat
from pathlib import Path

import pytest
import typer
from cryptography import x509
from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID
from typer.testing import CliRunner

from services.security import DEFAULT_IDENTITIES, add_identities, init_certs, load_certificate
from services.security.cli import acl_app, certs_app


@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory):
    return init_certs(tmp_path_factory.mktemp("certs"), [*DEFAULT_IDENTITIES, "operator"], days=30)


def _cn(cert: x509.Certificate) -> str:
    return cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value


def _verify_signed_by(cert: x509.Certificate, ca: x509.Certificate) -> None:
    ca.public_key().verify(
        cert.signature, cert.tbs_certificate_bytes, ec.ECDSA(cert.signature_hash_algorithm)
    )


def test_layout_has_ca_and_one_pair_per_identity(certs) -> None:
    base = certs.directory
    assert certs.ca_cert == base / "ca.pem" and certs.ca_key == base / "ca.key"
    assert set(certs.identities) == {*DEFAULT_IDENTITIES, "operator"}
    for name, paths in certs.identities.items():
        assert paths.cert == base / name / "cert.pem" and paths.cert.is_file()
        assert paths.key == base / name / "key.pem" and paths.key.is_file()


def test_private_keys_are_owner_only(certs) -> None:
    for path in [certs.ca_key, *(p.key for p in certs.identities.values())]:
        assert stat.S_IMODE(path.stat().st_mode) == 0o600, path


@pytest.mark.parametrize("identity", [*DEFAULT_IDENTITIES, "operator"])
def test_identity_certificate_names_usage_and_signature(certs, identity: str) -> None:
    ca = load_certificate(certs.ca_cert)
    cert = load_certificate(certs[identity].cert)
    assert _cn(cert) == identity
    assert cert.issuer == ca.subject
    _verify_signed_by(cert, ca)
    san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert "localhost" in san.get_values_for_type(x509.DNSName)
    assert ipaddress.ip_address("127.0.0.1") in san.get_values_for_type(x509.IPAddress)
    usage = cert.extensions.get_extension_for_class(x509.ExtendedKeyUsage).value
    assert {ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH} <= set(usage)
    assert cert.extensions.get_extension_for_class(x509.BasicConstraints).value.ca is False
    key = serialization.load_pem_private_key(certs[identity].key.read_bytes(), None)
    assert key.public_key().public_numbers() == cert.public_key().public_numbers()


def test_ca_is_a_self_signed_ca(certs) -> None:
    ca = load_certificate(certs.ca_cert)
    assert _cn(ca) == "teleop-ca" and ca.issuer == ca.subject
    assert ca.extensions.get_extension_for_class(x509.BasicConstraints).value.ca is True
    assert ca.extensions.get_extension_for_class(x509.KeyUsage).value.key_cert_sign
    _verify_signed_by(ca, ca)


def test_validity_window_is_the_requested_days(certs) -> None:
    now = dt.datetime.now(dt.UTC)
    for path in [certs.ca_cert, certs["master"].cert]:
        cert = load_certificate(path)
        assert cert.not_valid_before_utc <= now < cert.not_valid_after_utc
        lifetime = cert.not_valid_after_utc - now
        assert dt.timedelta(days=29) < lifetime <= dt.timedelta(days=30)


def test_another_ca_does_not_verify_our_certificates(certs, tmp_path: Path) -> None:
    rogue = init_certs(tmp_path, ["master"], ca_name="teleop-ca")  # same CA name, other key
    with pytest.raises(InvalidSignature):
        _verify_signed_by(load_certificate(rogue["master"].cert), load_certificate(certs.ca_cert))


def test_refuses_to_replace_a_ca_unless_forced(tmp_path: Path) -> None:
    first = init_certs(tmp_path, ["master"])
    before = first.ca_cert.read_bytes()
    with pytest.raises(FileExistsError, match=r"ca\.pem"):
        init_certs(tmp_path, ["slave"])
    assert first.ca_cert.read_bytes() == before and not (tmp_path / "slave").exists()
    forced = init_certs(tmp_path, ["master"], force=True)
    assert forced.ca_cert.read_bytes() != before
    _verify_signed_by(load_certificate(forced["master"].cert), load_certificate(forced.ca_cert))


def test_add_identities_uses_the_existing_ca(tmp_path: Path) -> None:
    paths = init_certs(tmp_path, ["master"])
    added = add_identities(tmp_path, ["camera"], hosts=["router.example.org"])
    cert = load_certificate(added["camera"].cert)
    _verify_signed_by(cert, load_certificate(paths.ca_cert))
    san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert "router.example.org" in san.get_values_for_type(x509.DNSName)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"identities": ["a/b"]}, "identity"),
        ({"identities": ["bad name"]}, "identity"),
        ({"identities": [".."]}, "identity"),
        ({"identities": []}, "identities"),
        ({"days": 0}, "days"),
    ],
)
def test_bad_arguments_name_the_argument(tmp_path: Path, kwargs: dict, match: str) -> None:
    args = {"identities": ["master"], **kwargs}
    with pytest.raises(ValueError, match=match):
        init_certs(tmp_path, **args)
    assert not (tmp_path / "ca.pem").exists()


def _cli() -> typer.Typer:
    app = typer.Typer()
    app.add_typer(certs_app, name="certs")
    app.add_typer(acl_app, name="acl")
    return app


def test_cli_certs_init_show_and_refusal(tmp_path: Path) -> None:
    runner = CliRunner()
    result = runner.invoke(_cli(), ["certs", "init", str(tmp_path), "--identity", "camera"])
    assert result.exit_code == 0, result.output
    assert _cn(load_certificate(tmp_path / "camera" / "cert.pem")) == "camera"
    assert all((tmp_path / n / "key.pem").is_file() for n in DEFAULT_IDENTITIES)
    again = runner.invoke(_cli(), ["certs", "init", str(tmp_path)])
    assert again.exit_code == 1 and "refusing" in again.output
    forced = runner.invoke(_cli(), ["certs", "init", str(tmp_path), "--force"])
    assert forced.exit_code == 0, forced.output
    shown = runner.invoke(_cli(), ["certs", "show", str(tmp_path)])
    assert shown.exit_code == 0 and "CN=camera" in shown.output and "CN=teleop-ca" in shown.output


def test_cli_acl_show_prints_an_access_control_section() -> None:
    result = CliRunner().invoke(_cli(), ["acl", "show", "--prefix", "lab", "--cell", "c7"])
    assert result.exit_code == 0, result.output
    assert '"default_permission": "deny"' in result.output and "lab/c7/master/pose" in result.output
    bad = CliRunner().invoke(_cli(), ["acl", "show", "--auth", "kerberos"])
    assert bad.exit_code == 2 and "auth" in bad.output


@pytest.mark.parametrize("args", [
    ["--host", "bad host"], ["--host", ""], ["--host", "-x.example"], ["--host", "a..b"],
    ["--days", "0"], ["--days", str(10**7)], ["--ca-name", "x" * 65], ["--identity", "a/b"],
])
def test_cli_certs_init_refuses_bad_names_before_writing(tmp_path: Path, args) -> None:
    result = CliRunner().invoke(_cli(), ["certs", "init", str(tmp_path / "certs"), *args])
    assert result.exit_code == 2, result.output
    assert "error:" in result.output
    assert not (tmp_path / "certs" / "ca.pem").exists()


def test_hosts_that_are_names_or_addresses_are_accepted(tmp_path: Path) -> None:
    paths = init_certs(tmp_path, ["router"], hosts=["router.example.org", "10.0.0.7", "fe80::1",
                                                    "*.lab.example", "Router-2"])
    san = load_certificate(paths.identities["router"].cert).extensions.get_extension_for_class(
        x509.SubjectAlternativeName).value
    assert "router.example.org" in san.get_values_for_type(x509.DNSName)
