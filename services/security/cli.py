"""``teleop certs ...`` and ``teleop acl ...``: typer sub-apps (mounted by services/cli.py).

    teleop certs init DIR [--identity NAME ...] [--host NAME ...] [--days N] [--force]
    teleop certs show DIR
    teleop acl show [--prefix teleop] [--cell cell0 ...] [--auth cert|usrpwd|both]
"""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path
from typing import Annotated

import typer

from services.security.acl import access_control_section
from services.security.certs import DEFAULT_IDENTITIES, init_certs, load_certificate
from services.security.defaults import default_policy

__all__ = ["acl_app", "certs_app"]

certs_app = typer.Typer(
    help="Certificates for TLS with mutual authentication (docs/security.md).",
    no_args_is_help=True,
    add_completion=False,
)
acl_app = typer.Typer(
    help="Zenoh access control for the router (docs/security.md).",
    no_args_is_help=True,
    add_completion=False,
)


@certs_app.command("init")
def certs_init(
    directory: Annotated[Path, typer.Argument(help="Where to write ca.pem and <identity>/.")],
    identity: Annotated[
        list[str] | None,
        typer.Option("--identity", "-i", help="Extra identity (repeatable), besides the six."),
    ] = None,
    host: Annotated[
        list[str] | None,
        typer.Option("--host", help="Extra DNS name / IP for every certificate's SAN."),
    ] = None,
    days: Annotated[int, typer.Option(help="Validity in days.")] = 365,
    ca_name: Annotated[str, typer.Option(help="Common name of the CA.")] = "teleop-ca",
    force: Annotated[bool, typer.Option(help="Replace an existing CA.")] = False,
) -> None:
    """Create a CA and one certificate + key per service identity (CN = the identity)."""
    names = [*DEFAULT_IDENTITIES, *(identity or [])]
    try:
        paths = init_certs(
            directory, names, ca_name=ca_name, days=days, hosts=host or [], force=force
        )
    except FileExistsError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(code=1) from None
    except ValueError as exc:  # a bad --host, --identity, --days or --ca-name
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(code=2) from None
    typer.echo(f"CA          {paths.ca_cert}  (key {paths.ca_key}: keep it offline)")
    for name, item in paths.identities.items():
        typer.echo(f"{name:<11} {item.cert}  {item.key}")


@certs_app.command("show")
def certs_show(directory: Annotated[Path, typer.Argument(help="A certs init directory.")]) -> None:
    """List the CA and the identity certificates with their names and expiry."""
    ca_path = directory / "ca.pem"
    if not ca_path.is_file():
        typer.echo(f"error: {ca_path} not found", err=True)
        raise typer.Exit(code=1)
    now = dt.datetime.now(dt.UTC)
    for path in [ca_path, *sorted(directory.glob("*/cert.pem"))]:
        cert = load_certificate(path)
        left = (cert.not_valid_after_utc - now).days
        cn = cert.subject.rfc4514_string()
        typer.echo(f"{cn:<22} expires {cert.not_valid_after_utc:%Y-%m-%d} ({left} d)  {path}")


@acl_app.command("show")
def acl_show(
    prefix: Annotated[str, typer.Option(help="Key prefix.")] = "teleop",
    cell: Annotated[list[str] | None, typer.Option(help="Cell (repeatable).")] = None,
    auth: Annotated[str, typer.Option(help="cert, usrpwd or both.")] = "cert",
) -> None:
    """Print the default policy as Zenoh's access_control section (JSON, valid json5)."""
    try:
        section = access_control_section(
            default_policy(auth),  # type: ignore[arg-type]
            prefix=prefix,
            cells=cell or ["cell0"],
        )
    except ValueError as exc:  # a bad --auth, --prefix or --cell
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(code=2) from None
    typer.echo(json.dumps({"access_control": section}, indent=2))
