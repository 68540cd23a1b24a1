"""Shared fixtures for the navigation tests: small networks built with netconvert from networks/small."""

from __future__ import annotations

import functools
import subprocess
from pathlib import Path

import pytest

from tests.conftest import run_cli

SMALL = Path(__file__).resolve().parents[2] / "networks" / "small"


def netconvert(out: Path, *extra: str, connections: str | None = None) -> Path:
    from navtactic.nav.networks import sumo_binary

    cmd = [
        str(sumo_binary("netconvert")),
        "-n",
        str(SMALL / "detour.nod.xml"),
        "-e",
        str(SMALL / "detour.edg.xml"),
        "-o",
        str(out),
        "--no-turnarounds",
        "--no-warnings",
        *extra,
    ]
    if connections:
        cmd += ["-x", str(SMALL / connections)]
    subprocess.run(cmd, check=True, capture_output=True)
    return out


@pytest.fixture(scope="session")
def nets(tmp_path_factory) -> dict[str, Path]:
    """detour (with junction lanes), plain (no junction lanes) and noleft (no left turn b -> c)."""
    d = tmp_path_factory.mktemp("nets")
    return {
        "detour": netconvert(d / "detour.net.xml"),
        "plain": netconvert(d / "plain.net.xml", "--no-internal-links"),
        "noleft": netconvert(
            d / "noleft.net.xml", "--no-internal-links", connections="detour_noleft.con.xml"
        ),
    }


@pytest.fixture(scope="session")
def cli():
    """Run the real navtactic CLI in a child process: cli("route", ...) -> CompletedProcess."""
    return functools.partial(run_cli, timeout=120)
