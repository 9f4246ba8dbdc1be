"""A test's cell config: a key prefix of its own, so that concurrent runs (other tests, other
checkouts on the same machine) never hear each other's messages."""

from __future__ import annotations

import uuid

from services.deployment.topology import LOCKSTEP_OVERRIDES
from teleop_config.cell import CellConfig, load_config


def unique_prefix() -> str:
    """A key prefix no other test run uses: ``test-<10 hex digits of a uuid4>``."""
    return f"test-{uuid.uuid4().hex[:10]}"


def cell_config(*, lockstep: bool = False, environ: dict[str, str] | None = None,
                **overrides) -> CellConfig:
    """``load_config`` with a :func:`unique_prefix`, then ``overrides`` (dotted keys, passed
    as ``**{"run.max_ticks": 1500}``). ``lockstep``: with the transport overrides of a lockstep
    cell (``LOCKSTEP_OVERRIDES``); ``environ`` as in ``load_config`` (``{}``: ignore the
    ``TELEOP__*`` variables of the environment)."""
    base: dict = {"transport.prefix": unique_prefix()}
    if lockstep:
        base["transport.json5_overrides"] = LOCKSTEP_OVERRIDES
    return load_config(overrides={**base, **overrides}, environ=environ)
