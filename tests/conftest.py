"""Shared fixtures: one enumerated thesis world per test session, and a CLI runner in a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from navtactic.grid.world import GridWorld


@pytest.fixture(scope="session")
def world() -> GridWorld:
    return GridWorld()


ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``python -m navtactic ARGS`` from the project root in a fresh process; capture what it prints.

    The root is the working directory (relative paths such as shipped config files resolve) and
    leads PYTHONPATH, so the checkout under test is the one imported.
    """
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    return subprocess.run([sys.executable, "-m", "navtactic", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=ROOT)


def assert_clean_error(proc: subprocess.CompletedProcess, code: int = 2, *words: str) -> None:
    """A bad input: the given exit code, one sentence on stderr naming all ``words``, no traceback."""
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = [line for line in proc.stderr.strip().splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: "), proc.stderr
    for w in words:
        assert w.lower() in lines[0].lower(), (w, lines[0])
