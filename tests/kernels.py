"""Compile (and cache) the batched simulator's numba kernels once, for a test run: ``python -m tests.kernels MARKER``.

A clean checkout has no numba cache, and the simulator's kernel takes about a minute to compile. Under pytest-xdist
every worker that meets the simulator would compile it at the same time; instead the test session starts this in
the background (tests/conftest.py), the workers run other tests meanwhile, and the simulator's tests wait for
MARKER (tests/highway/conftest.py), which holds ``ok`` or, if compiling failed, the error (the tests then compile
on their own and fail where the simulator is wrong).
"""

from __future__ import annotations

import sys
import traceback
from pathlib import Path

import numpy as np


def compile_kernels() -> None:
    """One step of the highway and of the corridor on the batched simulator: every kernel compiles and is cached."""
    from navtactic.highway.sim.simulator import BatchedHighway

    for name, overrides in (
        ("highway-fast", None),
        ("corridor", {"route": {"net": "corridor-drop", "from": "ab", "to": "cd"}}),
    ):
        sim = BatchedHighway(name, 2, overrides)
        sim.reset([0, 1])
        sim.step(np.zeros((2, 2), dtype=np.float32))


if __name__ == "__main__":
    marker = Path(sys.argv[1])
    try:
        compile_kernels()
        result = "ok"
    except Exception:  # noqa: BLE001 - reported to the waiting tests, which then compile on their own
        result = traceback.format_exc()
    tmp = marker.with_suffix(".tmp")
    tmp.write_text(result, encoding="utf-8")
    tmp.replace(marker)
