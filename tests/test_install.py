"""A regular (non-editable) install offers what the checkout offers: the wheel, in a fresh virtual
environment, routes on generated and hand-written networks from a folder outside the checkout, with
its cache in the per-user folder or in ``$NAVTACTIC_CACHE``.

Slow (it builds the wheel and installs it with every dependency); ``.ci/run`` runs it once.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT

pytestmark = pytest.mark.slow


def run(*cmd, cwd: Path, env: dict | None = None, timeout: float = 1800) -> str:
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, (cmd, proc.stdout[-2000:], proc.stderr[-4000:])
    return proc.stdout


def last_json(text: str) -> dict:
    return json.loads(text.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> tuple[Path, Path]:
    """(the fresh environment's bin folder, a working folder outside the checkout)."""
    tmp = tmp_path_factory.mktemp("install")
    run(sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", tmp / "dist", ROOT, cwd=tmp)
    (wheel,) = (tmp / "dist").glob("navtactic-*.whl")
    run(sys.executable, "-m", "venv", tmp / "env", cwd=tmp)
    pip = tmp / "env" / "bin" / "pip"
    run(pip, "install", "-q", "torch==2.13.0", cwd=tmp)  # the CPU build first (any other may pull CUDA)
    run(pip, "install", "-q", wheel, cwd=tmp)
    work = tmp / "elsewhere"
    work.mkdir()
    return tmp / "env" / "bin", work


def clean_env(**extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NAVTACTIC_CACHE", "VIRTUAL_ENV")}
    return {**env, **extra}


def test_wheel_routes_on_generated_and_shipped_networks_outside_the_checkout(installed):
    bin_dir, work = installed
    home = work / "xdg-cache"
    env = clean_env(XDG_CACHE_HOME=str(home))
    where = run(bin_dir / "python", "-c", "import navtactic; print(navtactic.__file__)", cwd=work, env=env)
    assert Path(where.strip()).is_relative_to(bin_dir.parent) and not Path(where.strip()).is_relative_to(ROOT)
    route = last_json(
        run(bin_dir / "navtactic", "route", "grid-5", "--from", "A0A1", "--to", "D4E4", "--json", cwd=work, env=env)
    )
    assert route["edges"][0] == "A0A1" and route["edges"][-1] == "D4E4" and len(route["edges"]) == 8
    assert list((home / "navtactic" / "networks").glob("grid-5-*.net.xml"))  # the per-user cache
    assert list((home / "navtactic" / "networks" / "graphs").glob("grid-5-*.npz"))
    detour = last_json(
        run(
            bin_dir / "navtactic",
            "route",
            "detour-plain",
            "--from",
            "a",
            "--to",
            "out",
            "--metric",
            "length",
            "--json",
            cwd=work,
            env=env,
        )
    )
    assert detour["edges"] == ["a", "b", "c", "out"]
    # the same known networks as the checkout
    listed = last_json(run(bin_dir / "navtactic", "networks", "list", "--json", cwd=work, env=env))
    from navtactic.nav.networks import known_networks

    assert [r["name"] for r in listed["networks"]] == [n.name for n in known_networks()]
    # NAVTACTIC_CACHE puts the cache elsewhere
    other = work / "other-cache"
    run(
        bin_dir / "navtactic",
        "route",
        "grid-5",
        "--from",
        "A0A1",
        "--to",
        "D4E4",
        cwd=work,
        env=clean_env(XDG_CACHE_HOME=str(home), NAVTACTIC_CACHE=str(other)),
    )
    assert list(other.glob("grid-5-*.net.xml"))


def test_wheel_trains_and_evaluates_a_grid_policy(installed):
    bin_dir, work = installed
    out = work / "dqn"
    trained = last_json(
        run(
            bin_dir / "navtactic",
            "grid",
            "train",
            "--algo",
            "dqn",
            "--out",
            out,
            "--updates",
            "20",
            "--train-grids",
            "300",
            "--test-grids",
            "100",
            "--no-progress",
            "--json",
            cwd=work,
            env=clean_env(),
        )
    )
    evaluated = last_json(run(bin_dir / "navtactic", "grid", "eval", out, "--json", cwd=work, env=clean_env()))
    assert {k: evaluated[k] for k in trained["metrics"]["test"]} == trained["metrics"]["test"]
    # the shipped NEAT configs are package data too
    run(
        bin_dir / "navtactic",
        "grid",
        "train",
        "--algo",
        "neat",
        "--out",
        work / "neat",
        "--generations",
        "1",
        "--train-grids",
        "100",
        "--test-grids",
        "50",
        "--workers",
        "1",
        "--neat-set",
        "NEAT.pop_size=10",
        "--no-progress",
        cwd=work,
        env=clean_env(),
    )
    assert (work / "neat" / "genome.json").is_file()
