"""Compile (and cache) the numba kernels once, for a test run: ``python -m tests.kernels MARKER``.

A clean checkout has no numba cache, and the batched simulator's kernels take about 40 s to compile. Under
pytest-xdist every worker that meets the simulator would compile it at the same time; instead the test session starts
this in the background (tests/conftest.py), the workers run other tests meanwhile, and the simulator's tests wait for
MARKER (tests/highway/conftest.py), which holds ``ok`` or, if compiling failed, the error (the tests then compile
on their own and fail where the simulator is wrong). The grid's NEAT rollout (a few seconds) compiles first and
nothing waits for it: it is cached before most workers and fresh test processes meet it, instead of compiling in each.
"""

from __future__ import annotations

import sys
import traceback
from pathlib import Path

import numpy as np


def compile_grid_kernels() -> None:
    """Two generations of a tiny grid NEAT run: the rollout kernel compiles and is cached."""
    import tempfile

    from navtactic.grid.job import GridTrainJob
    from navtactic.grid.level import fit_grid_policy

    with tempfile.TemporaryDirectory() as folder:
        options = {"generations": 2, "workers": 1, "neat_set": ["NEAT.pop_size=6"]}
        job = GridTrainJob(
            "neat", 0, Path(folder) / "neat", train_grids=20, test_grids=10, progress=False, options=options
        )
        fit_grid_policy(job)


def compile_kernels() -> None:
    """One step of the highway and of the corridor on the batched simulator: every kernel compiles and is cached."""
    from navtactic.highway.sim.simulator import BatchedHighway

    for name, overrides in (
        ("highway-fast", None),
        ("highway-fast", {"residual": 1.0}),  # the ego's IDM+MOBIL
        ("corridor", {"route": {"net": "corridor-drop", "from": "ab", "to": "cd"}}),
    ):
        sim = BatchedHighway(name, 2, overrides)
        sim.reset([0, 1])
        sim.step(np.zeros((2, 2), dtype=np.float32))


if __name__ == "__main__":
    marker = Path(sys.argv[1])
    try:
        compile_grid_kernels()
        compile_kernels()
        result = "ok"
    except Exception:  # noqa: BLE001 - reported to the waiting tests, which then compile on their own
        result = traceback.format_exc()
    tmp = marker.with_suffix(".tmp")
    tmp.write_text(result, encoding="utf-8")
    tmp.replace(marker)
