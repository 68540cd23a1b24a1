"""Fixtures of the grid tests."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from navtactic.grid.world import GridSpec, GridWorld, shared_world


@pytest.fixture(scope="session")
def world_of() -> Callable[[GridSpec | None], GridWorld]:
    """The process's grid world of a spec (the library's :func:`~navtactic.grid.world.shared_world`, which
    training and evaluation read too, so each spec's grids and A*'s steps are enumerated once per process)."""
    return shared_world
