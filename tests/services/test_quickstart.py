"""The README's quickstart: exactly two command lines (the demo, the tests), the test line is
what ``.ci/run`` runs, and ``.ci/system-packages`` covers what the tests skip without."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _quickstart() -> list[str]:
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Quickstart[^\n]*\n\n```bash\n(.*?)\n```", text, re.S)
    assert block is not None, "README.md: no ```bash block right under ## Quickstart"
    return block.group(1).splitlines()


def test_the_quickstart_is_two_lines_the_demo_and_the_tests():
    demo, tests = _quickstart()
    assert demo.endswith("&& teleop demo") and "pip install -e ." in demo
    assert tests.endswith("&& python -m pytest -q") and "pip install -e '.[test]'" in tests
    assert tests.startswith("sh .ci/system-packages --test && ")
    assert demo.startswith("sh .ci/system-packages && ")


def test_ci_runs_the_readme_test_line():
    printed = subprocess.run([str(ROOT / ".ci" / "run"), "--print"], capture_output=True,
                             text=True, check=True).stdout.strip()
    assert printed == _quickstart()[1].replace(".venv", ".ci-venv")


def test_the_system_packages_script_names_what_the_skipped_tests_need():
    script = (ROOT / ".ci" / "system-packages").read_text()
    for package in ("chromium", "iproute2", "python3-venv"):
        assert package in script
    subprocess.run(["sh", "-n", str(ROOT / ".ci" / "system-packages")], check=True)
