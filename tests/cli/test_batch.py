"""Bad input to `navtactic run`, `report` and `compare`: one sentence naming file and key (or address), exit 2."""

from __future__ import annotations

import itertools
import json
import math
import shutil
import socket
import tomllib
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


@pytest.mark.slow  # a batch in a fresh process with a worker pool, about 8 s; .ci/run runs it after the suite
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


def expected_cells(path: Path) -> list[tuple[str, str, dict, int | None]]:
    """The cells a scenario file asks for, worked out from its TOML: (experiment, policy, swept values, seed)
    in file order, experiments and policies as written; a policy's sweeps (the experiment's and its own, a key
    once, the policy's value list winning) in their cartesian product, the first key outermost, each with the
    policy's seeds (its own, else the experiment's, else 0, 1 and 2) when its learner trains, once (seed
    None) when it does not; a policy ``trained_in`` another gives for each of its own sweep's values every
    cell of that one (its swept values and seeds). Presets (``extends``, ``preset``) merged in, table by
    table."""
    from navtactic import registry

    data = tomllib.loads(path.read_text(encoding="utf-8"))
    extends = data.get("extends", [])
    presets: dict = {}
    for name in [extends] if isinstance(extends, str) else extends:
        presets |= tomllib.loads((path.parent / name).read_text(encoding="utf-8"))["presets"]

    def merged(base: dict, own: dict) -> dict:
        out = dict(base)
        for k, v in own.items():
            out[k] = merged(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
        return out

    def resolved(table: dict) -> dict:
        own = {k: v for k, v in table.items() if k != "preset"}
        return merged(resolved(presets[table["preset"]]), own) if "preset" in table else own

    def values(sweep: dict, prefix: str = "") -> dict[str, list]:
        out: dict[str, list] = {}
        for k, v in sweep.items():
            key = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict) and not {"start", "stop", "step"} & set(v):
                out |= values(v, key)
            elif isinstance(v, dict):  # a range, its stop included when reached
                n = int(math.floor((v["stop"] - v["start"]) / v["step"] + 1e-9)) + 1
                out[key] = [round(v["start"] + i * v["step"], 12) for i in range(n)]
            else:
                out[key] = list(v)
        return out

    def cells(ename: str, pname: str) -> list[tuple[dict, int | None]]:
        exp = data["experiments"][ename]
        pol = resolved(exp["policies"][pname])
        sweeps = values(exp.get("sweep", {})) | values(pol.get("sweep", {}))
        combos = [dict(zip(sweeps, combo, strict=True)) for combo in itertools.product(*sweeps.values())]
        if "trained_in" in pol:
            source = cells(pol["trained_in"]["experiment"], pol["trained_in"]["policy"])
            return [({**params, **own}, seed) for own in combos for params, seed in source]
        if not registry.learner(exp["level"], pol["algo"]).trains:
            return [(own, None) for own in combos]
        return [(own, seed) for own in combos for seed in pol.get("seeds") or exp.get("seeds", [0, 1, 2])]

    return [
        (ename, pname, params, seed)
        for ename, exp in data["experiments"].items()
        for pname in exp["policies"]
        for params, seed in cells(ename, pname)
    ]


def test_every_shipped_scenario_passes_the_checks_before_a_run():
    """Every shipped scenario passes the checks a run makes before anything trains (learner options, networks,
    edges and closures), and gives the cells its file asks for: the experiments, policies, swept values and
    training seeds in order and number; each training cell comes back with its own learner's resolved
    configuration (worked out here once per distinct training input)."""
    from navtactic.batch.worker import resolved_training

    for path in sorted((ROOT / "scenarios").glob("*.toml")):
        scenarios, cells = load_cells([path])
        checked = preflight(scenarios, cells)
        name = tomllib.loads(path.read_text(encoding="utf-8"))["name"]
        assert list(scenarios) == [name] and {c.scenario for c in cells} == {name}, path
        assert [(c.experiment, c.policy, c.params, c.seed) for c in cells] == expected_cells(path), path
        assert len(checked) == len(cells), path
        own: dict[str, dict] = {}
        for before, after in zip(cells, checked, strict=True):
            assert (after.experiment, after.policy, after.params, after.seed) == (
                before.experiment,
                before.policy,
                before.params,
                before.seed,
            ), path
            assert (after.train is None) == (before.train is None) == (before.seed is None), (path, before.label)
            if after.train is not None:
                inputs = json.dumps([before.level, before.train], sort_keys=True)
                if inputs not in own:
                    own[inputs] = resolved_training(before)
                assert after.train == {**before.train, "resolved": own[inputs]}, (path, before.label)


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
