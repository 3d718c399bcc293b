"""The one lint authority: ruff check and ruff format over src/, test/ and benchmarks/ (pyproject.toml)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREES = ["src", "test", "benchmarks"]


def _ruff(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ruff", *args, "--no-cache", *TREES],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_ruff_check_is_clean() -> None:
    proc = _ruff("check", "--output-format=concise")
    assert proc.returncode == 0, f"ruff found problems:\n{proc.stdout}{proc.stderr}"


def test_ruff_format_is_clean() -> None:
    proc = _ruff("format", "--check", "--diff")
    assert proc.returncode == 0, f"ruff format would change:\n{proc.stdout[-4000:]}{proc.stderr}"
