"""The learners' progress bar leaves the process as it found it."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import ROOT

FIRST_BAR = """
import random
state = random.getstate()
from navtactic.learn.progress import TrainingProgress
with TrainingProgress(False, "run", 3) as bar:
    bar.advance("status")
assert random.getstate() == state, "the first progress bar of a process changed Python's random state"
"""


def test_the_first_progress_bar_of_a_process_keeps_pythons_random_state():
    """rich draws from Python's global random state when it is first imported; the first training of a process
    (the first bar) must not change the state its caller sees. A fresh process: here rich is long imported."""
    proc = subprocess.run([sys.executable, "-c", FIRST_BAR], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
