"""Fixtures of the SUMO drive tests: the navigation tests' small networks and their runner (a drive in a child
process of its own)."""

from __future__ import annotations

from tests.nav.conftest import cli, nets  # noqa: F401
