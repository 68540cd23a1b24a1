"""Shared fixtures for the navigation tests (and the CLI's and SUMO drive's): the small hand-written networks,
built from their recipes."""

from __future__ import annotations

from pathlib import Path

import pytest
import sumolib

from tests.conftest import run_cli


@pytest.fixture(scope="session")
def nets() -> dict[str, Path]:
    """detour (with junction lanes), plain (no junction lanes) and noleft (no left turn b -> c)."""
    from navtactic.nav.networks import resolve_network

    return {
        key: resolve_network(name)
        for key, name in (("detour", "detour"), ("plain", "detour-plain"), ("noleft", "detour-noleft"))
    }


def edge_sum(path: Path, edges: list[str], metric: str) -> float:
    """Length or free-flow time of ``edges`` summed from their first lanes, read with sumolib."""
    net = sumolib.net.readNet(str(path))
    total = 0.0
    for e in edges:
        lane = net.getEdge(e).getLanes()[0]
        total += lane.getLength() if metric == "length" else lane.getLength() / lane.getSpeed()
    return total


@pytest.fixture(scope="session")
def cli():
    """Run the real navtactic CLI: cli("route", ...) -> CompletedProcess. A drive runs in a child process of
    its own (libsumo allows one simulation per process), everything else in this one."""
    return lambda *args: run_cli(*args, fresh=args[0] == "drive", timeout=120)
