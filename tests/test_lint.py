"""Lint as policy (STYLE.md): ruff, configured in pyproject.toml, is clean on the packages and
the tests."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_is_clean():
    if shutil.which("ruff") is None and subprocess.run(
            [sys.executable, "-m", "ruff", "--version"], capture_output=True).returncode != 0:
        pytest.skip("ruff is not installed (it is in the test extra)")
    run = subprocess.run([sys.executable, "-m", "ruff", "check", "rodmag", "lattices",
                          "validation", "tests", "--output-format", "concise"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
