"""Bad input to `navtactic run`, `report` and `compare`: one sentence naming file and key (or address), exit 2."""

from __future__ import annotations

import json
import shutil
import socket
from pathlib import Path

import pytest

from navtactic.batch.runner import load_cells, preflight
from tests.conftest import ROOT, assert_clean_error, run_cli

GOOD = """
name = "good"
[experiments.g]
level = "grid"
seeds = [0]
env = { train_grids = 50, test_grids = 20 }
[experiments.g.policies.astar]
algo = "astar"
"""


def write(tmp_path: Path, body: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(body, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("body", "words"),
    [
        (
            GOOD.replace('algo = "astar"', 'algo = "astar"\ncolour = "red"'),
            ["unknown key", "experiments.g.policies.astar.colour"],
        ),
        (GOOD.replace("seeds = [0]", 'seeds = "zero"'), ["experiments.g.seeds", "list"]),
        (GOOD.replace('level = "grid"', 'level = "ocean"'), ["experiments.g.level", "ocean"]),
        (GOOD.replace('algo = "astar"', 'algo = "telepathy"'), ["experiments.g.policies.astar.algo", "telepathy"]),
        (
            GOOD.replace('algo = "astar"', 'algo = "dqn"\nsweep = { "options.lr" = [] }'),
            ["experiments.g.policies.astar.sweep.options.lr", "empty"],
        ),
        (
            GOOD.replace('algo = "astar"', 'algo = "dqn"\noptions = { wings = 2 }'),
            ["experiments.g.policies.astar", "wings"],
        ),
        (
            GOOD.replace('algo = "astar"', 'algo = "neat"\nsweep = { options = { workers = [1, 2] } }'),
            ["experiments.g.policies.astar.options.workers", "--workers"],
        ),
        (GOOD.replace("train_grids = 50", "train_grids = 50000"), ["experiments.g.env", "50,000"]),
        (
            GOOD.replace('level = "grid"', 'level = "corridor"')
            .replace("env = { train_grids = 50, test_grids = 20 }", 'env = { net = "A10KW", from = "no-such-edge" }')
            .replace('"astar"', '"idm"'),
            ["experiments.g.env", "no-such-edge"],
        ),
        (
            GOOD.replace('level = "grid"', 'level = "corridor"')
            .replace("env = { train_grids = 50, test_grids = 20 }", 'env = { net = "Atlantis" }')
            .replace('"astar"', '"idm"'),
            ["experiments.g.env", "Atlantis"],
        ),
        (
            GOOD.replace('level = "grid"', 'level = "navigation"').replace(
                "env = { train_grids = 50, test_grids = 20 }",
                'env = { net = "DRT", from = "143308562#2", to = "nowhere" }',
            ),
            ["experiments.g.env", "nowhere"],
        ),
        (
            GOOD.replace('level = "grid"', 'level = "navigation"').replace(
                "env = { train_grids = 50, test_grids = 20 }",
                'env = { net = "DRT", from = "143308562#2", to = "318210389#0", closures = ["junction:atlantis"] }',
            ),
            ["experiments.g.env", "atlantis"],
        ),
        ("name = [", ["is not valid toml"]),
    ],
)
def test_bad_scenarios_exit_2_with_one_sentence(tmp_path, body, words):
    path = write(tmp_path, body)
    proc = run_cli("run", path, "--out", tmp_path / "out")
    assert_clean_error(proc, 2, str(path.name), *words)
    assert not (tmp_path / "out").exists()  # nothing written


@pytest.fixture(scope="module")
def good_run(tmp_path_factory) -> Path:
    """One finished run of GOOD (one cell, run in a worker process of its own); a test copies it."""
    tmp = tmp_path_factory.mktemp("good")
    out = tmp / "out"
    proc = run_cli("run", write(tmp, GOOD), "--out", out)
    assert proc.returncode == 0, proc.stderr
    return out


def test_a_folder_of_another_scenario_is_refused_untouched(tmp_path, good_run):
    out = tmp_path / "out"
    shutil.copytree(good_run, out)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    other = write(tmp_path, GOOD.replace('name = "good"', 'name = "other"'), "other.toml")
    proc = run_cli("run", other, "--out", out)
    assert_clean_error(proc, 2, str(out), "good", "other")
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    stranger = tmp_path / "stranger"
    stranger.mkdir()
    (stranger / "notes.txt").write_text("mine", encoding="utf-8")
    assert_clean_error(run_cli("run", other, "--out", stranger), 2, str(stranger), "no batch run")
    assert sorted(p.name for p in stranger.iterdir()) == ["notes.txt"]


def test_a_ray_address_that_does_not_answer(tmp_path):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = run_cli(
        "run",
        write(tmp_path, GOOD),
        "--out",
        tmp_path / "out",
        "--backend",
        "ray",
        "--ray-address",
        f"127.0.0.1:{port}",
        fresh=True,
    )
    assert_clean_error(proc, 2, f"127.0.0.1:{port}", "does not answer")
    assert not (tmp_path / "out").exists()


def test_bad_options_and_folders(tmp_path, good_run):
    path = write(tmp_path, GOOD)
    assert_clean_error(run_cli("run", path, "--workers", "0", "--out", tmp_path / "o"), 2, "--workers")
    assert_clean_error(run_cli("run", path, "--backend", "slurm", "--out", tmp_path / "o"), 2, "--backend", "slurm")
    assert_clean_error(run_cli("run", tmp_path / "missing.toml"), 2, "missing.toml", "does not exist")
    assert_clean_error(run_cli("report", tmp_path), 2, "batch.json")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "batch.json").write_text("{", encoding="utf-8")
    assert_clean_error(run_cli("report", bad), 2, "batch.json")
    out = tmp_path / "o"
    assert_clean_error(run_cli("run", path, "--out", out, "--reuse", tmp_path), 2, "--reuse", "batch.json")
    assert not out.exists()  # refused before anything is written
    shutil.copytree(good_run, out)
    assert_clean_error(run_cli("run", path, "--out", out, "--reuse", out), 2, "--reuse", "output folder")


def test_report_of_an_unfinished_batch_names_what_is_missing(tmp_path, good_run):
    out = tmp_path / "out"
    shutil.copytree(good_run, out)
    record = json.loads((out / "batch.json").read_text(encoding="utf-8"))
    for cell in (out / "cells").iterdir():
        cell.unlink()
    assert_clean_error(run_cli("report", out), 2, "lacks 1 of its 1 cells", "navtactic run")
    assert record["scenarios"]["good"]["scenario"]["name"] == "good"


def test_a_cell_that_fails_in_its_worker_is_one_sentence(tmp_path):
    body = """
name = "fails"
[experiments.hw]
level = "highway"
env = { scenario = "highway-fast", settings = { duration = 2, observation = { type = "Nonexistent" } } }
eval = { episodes = 1 }
[experiments.hw.policies.idm]
algo = "idm"
"""
    out = tmp_path / "out"
    proc = run_cli("run", write(tmp_path, body), "--out", out)
    assert_clean_error(proc, 2, "cell idm of fails/hw failed", "observation type")
    assert not list((out / "cells").glob("*.json")) and not (out / "summary.csv").exists()


def test_every_shipped_scenario_passes_the_checks_before_a_run():
    for path in sorted((ROOT / "scenarios").glob("*.toml")):
        scenarios, cells = load_cells([path])
        preflight(scenarios, cells)  # learner options, networks, edges and closures: nothing trains
        assert cells, path


def test_only_runs_the_named_experiments_in_a_folder_of_their_own(tmp_path):
    two = GOOD + GOOD.split("\n", 2)[2].replace("experiments.g", "experiments.h").replace("seeds = [0]", "seeds = [1]")
    path = write(tmp_path, two)
    out = tmp_path / "out"
    proc = run_cli("run", path, "--out", out, "--only", "h", "--json")
    assert proc.returncode == 0, proc.stderr
    cells = json.loads((out / "batch.json").read_text(encoding="utf-8"))["cells"]
    assert {c["experiment"] for c in cells} == {"h"}
    assert "| astar |" in (out / "summary.md").read_text(encoding="utf-8")
    before = sorted(p.name for p in out.rglob("*"))
    assert_clean_error(run_cli("run", path, "--out", out), 2, "holds h of good", "every experiment")
    assert_clean_error(run_cli("run", path, "--out", tmp_path / "new", "--only", "x"), 2, "--only", "x", "g, h")
    assert sorted(p.name for p in out.rglob("*")) == before
