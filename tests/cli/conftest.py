"""Fixtures of the CLI tests: the navigation tests' small networks and their runner, and A* once per grid task."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from tests.nav.conftest import cli, nets  # noqa: F401

_OPTIMAL: dict = {}


@pytest.fixture(scope="module")
def shared_astar() -> Iterator[None]:
    """A*'s step counts of a grid task (the optimal-step figures, and NEAT's best return per grid) computed once
    for the tests of a module that uses this, not once in every command that enumerates the grids anew: about
    1.5 s for the thesis task's 43,472 grids, the larger part of a NEAT command that refuses a bad config. The
    counts are the same either way (a pure function of the task); for tests whose subject they are not."""
    from navtactic.grid.world import GridWorld

    original = GridWorld.optimal_steps

    def optimal_steps(self: GridWorld) -> np.ndarray:
        if self.spec not in _OPTIMAL:
            _OPTIMAL[self.spec] = original(self)
        return _OPTIMAL[self.spec]

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(GridWorld, "optimal_steps", optimal_steps)
        yield
