"""Fixtures of the grid tests: training and evaluation in this process build each spec's grid world once."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest

import navtactic.grid.job as grid_job
import navtactic.grid.neat as grid_neat
from navtactic.grid.world import GridSpec, GridWorld


@pytest.fixture(scope="session")
def world_of(world: GridWorld) -> Callable[[GridSpec | None], GridWorld]:
    """The session's grid world of a spec, built when first asked for (the thesis's is ``world``)."""
    worlds = {world.spec: world}

    def of(spec: GridSpec | None = None) -> GridWorld:
        spec = spec or GridSpec()
        if spec not in worlds:
            worlds[spec] = GridWorld(spec)
        return worlds[spec]

    return of


@pytest.fixture(scope="module", autouse=True)
def shared_worlds(world_of: Callable[[GridSpec | None], GridWorld]) -> Iterator[None]:
    """Training and evaluation in this process (:mod:`navtactic.grid.job`, the NEAT policy's encoding) take
    the session's world of a spec instead of enumerating it again. Enumerating the thesis's 43,472 grids and
    A*'s step count on each of them (which NEAT's fitness and the metrics read) take some seconds, the same
    every time (test_world.py: ``test_deterministic_order``), and most training runs here are shorter than
    that. A run in a process of its own (the killed run of test_neat.py) still builds its own."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(grid_job, "GridWorld", world_of)
        patch.setattr(grid_neat, "GridWorld", world_of)
        yield
