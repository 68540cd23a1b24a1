"""Fixtures of the highway tests: the simulator's kernels compiled once for the whole test run."""

from __future__ import annotations

import pytest

from tests.conftest import wait_for_kernels


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels() -> None:
    """Wait for the session's background compile of the batched simulator (tests/kernels.py), if one runs."""
    wait_for_kernels()
