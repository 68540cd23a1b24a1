"""Running the staged SUMO drives of :mod:`tests.sumo.situations` from a test: in a child process, since libsumo
holds one simulation a process and the tests' own process stays free of it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path


def in_child(*names: str) -> dict:
    """The staged drives ``names``, one after another in a child process (the tests' own process stays free of
    libsumo), by name."""
    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(root), os.environ.get("PYTHONPATH")]))}
    proc = subprocess.run(
        [sys.executable, "-m", "tests.sumo.situations", *names],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        cwd=root,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])
