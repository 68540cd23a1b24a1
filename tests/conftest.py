"""Shared fixtures: one enumerated thesis world per test session, and a CLI runner in a subprocess."""

from __future__ import annotations

import subprocess
import sys

import pytest

from navtactic.grid.world import GridWorld


@pytest.fixture(scope="session")
def world() -> GridWorld:
    return GridWorld()


def run_cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``python -m navtactic ARGS`` in a fresh process and capture what it prints."""
    return subprocess.run([sys.executable, "-m", "navtactic", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def assert_clean_error(proc: subprocess.CompletedProcess, code: int = 2, words: str = "") -> None:
    """A bad input: the given exit code, one sentence on stderr, no traceback."""
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = [line for line in proc.stderr.strip().splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: "), proc.stderr
    assert words.lower() in lines[0].lower(), (words, lines[0])
