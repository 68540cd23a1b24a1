"""Fixtures of the CLI tests: the navigation tests' small networks and their runner."""

from tests.nav.conftest import cli, nets  # noqa: F401
