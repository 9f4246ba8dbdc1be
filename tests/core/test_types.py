"""The type check of teleop_core: ``python -m mypy teleop_core`` with the ``[tool.mypy]``
configuration of pyproject.toml (every function annotated, numpy's types) passes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_mypy_passes_on_teleop_core(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "mypy_cache"),
         "teleop_core"],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, f"mypy teleop_core failed:\n{result.stdout}{result.stderr}"
    assert "Success" in result.stdout, result.stdout


def test_teleop_core_ships_its_type_marker():
    assert (ROOT / "teleop_core" / "py.typed").is_file()
