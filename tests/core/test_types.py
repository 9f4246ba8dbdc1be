"""The type check of the core and the wire protocol: ``python -m mypy teleop_core
teleop_wire`` with the ``[tool.mypy]`` configuration of pyproject.toml (every function
annotated, numpy's types) passes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_mypy_passes_on_teleop_core_and_teleop_wire(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "mypy_cache"),
         "teleop_core", "teleop_wire"],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, f"mypy failed:\n{result.stdout}{result.stderr}"
    assert "Success" in result.stdout, result.stdout


@pytest.mark.parametrize("package", ["teleop_core", "teleop_wire"])
def test_the_typed_packages_ship_their_type_marker(package):
    assert (ROOT / package / "py.typed").is_file()
