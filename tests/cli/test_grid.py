"""The grid commands through the real CLI: the JSON contract and every bad input of the issue."""

from __future__ import annotations

import json

import pytest

from tests.conftest import assert_clean_error, run_cli

TINY = ["--train-grids", "400", "--test-grids", "200", "--updates", "40", "--hidden", "16", "--no-progress"]
"""A tiny budget and a small network: the network is not the subject here."""


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "dqn"
    proc = run_cli("grid", "train", "--algo", "dqn", "--seed", "0", "--out", out, *TINY, "--json")
    assert proc.returncode == 0, proc.stderr
    return out, json.loads(proc.stdout.strip().splitlines()[-1])


def test_train_json_contract(trained):
    out, result = trained
    sidecar = json.loads((out / "policy.json").read_text())
    assert result["train_seconds"] == sidecar["train_seconds"] and result["metrics"] == sidecar["metrics"]
    assert set(result["metrics"]) == {"train", "test", "all"}
    assert [result["metrics"][s]["grids"] for s in ("train", "test", "all")] == [400, 200, 43_472]


@pytest.mark.parametrize("split,grids", [("test", 200), ("all", 43_472), ("train", 400)])
def test_eval_json_contract(trained, split, grids):
    out, result = trained
    proc = run_cli("grid", "eval", out, "--split", split, "--json")
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["grids"] == grids and (got["kind"], got["split"]) == ("dqn", split)
    # a fresh process evaluates the saved policy to exactly the figures training reported
    assert {k: v for k, v in got.items() if k not in ("kind", "split")} == result["metrics"][split]


@pytest.mark.parametrize(
    "args,words",
    [
        (["--algo", "sarsa"], "unknown grid algorithm 'sarsa'"),
        (["--algo", "dqn", "--updates", "0"], "must be positive"),
        (["--algo", "dqn", "--epochs", "-3"], "must be positive"),
        (["--algo", "dqn", "--train-grids", "40000", "--test-grids", "5000"], "larger than"),
        (["--algo", "dqn", "--grid-size", "2"], "at least 3x3"),
        (["--algo", "dqn", "--walls", "14"], "do not fit"),
        (["--algo", "dqn", "--optimizer", "lbfgs"], "optimizer takes one of sgd"),
        (["--algo", "dqn-thesis", "--updates", "5"], "does not take"),
        (["--algo", "dqn", "--hidden", "10,x"], "--hidden"),
        (["--algo", "dqn", "--set", "batch=abc"], "batch takes a whole number"),
        (["--algo", "dqn", "--set", "batch=0"], "at least 1"),
        (["--algo", "dqn", "--set", "view=cnn"], "takes one of"),
        (["--algo", "dqn", "--set", "loss=l1"], "takes one of"),
        (["--algo", "dqn", "--set", "warp=9"], "does not take"),
        (["--algo", "dqn", "--set", "novalue"], "KEY=VALUE"),
        (["--algo", "dqn", "--reward", "steps"], "thesis reward only"),
    ],
)
def test_bad_train_inputs(tmp_path, args, words):
    out = tmp_path / "out"
    assert_clean_error(run_cli("grid", "train", "--out", out, *args), 2, words)
    assert not out.exists()


def test_train_refuses_a_foreign_non_empty_folder(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    assert_clean_error(run_cli("grid", "train", "--algo", "dqn", "--out", tmp_path, *TINY), 2, "not empty")
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_eval_bad_model_dirs(tmp_path, trained):
    assert_clean_error(run_cli("grid", "eval", tmp_path / "missing"), 2, "does not exist")
    assert_clean_error(run_cli("grid", "eval", tmp_path), 2, "policy.json")
    (tmp_path / "policy.json").write_text("{not json")
    assert_clean_error(run_cli("grid", "eval", tmp_path), 2, "not valid JSON")
    (tmp_path / "policy.json").write_text(json.dumps({"kind": "sac"}))
    assert_clean_error(run_cli("grid", "eval", tmp_path), 2, "not a grid policy")
    (tmp_path / "policy.json").write_text(json.dumps({"kind": "sac", "level": "highway"}))
    assert_clean_error(run_cli("grid", "eval", tmp_path), 2, "holds a highway policy, not a grid policy")
    out, _ = trained
    assert_clean_error(run_cli("grid", "eval", out, "--split", "validation"), 2, "unknown split")


def test_eval_model_of_another_grid_size_or_corrupt_weights(tmp_path, trained):
    import shutil

    out, _ = trained
    foreign = tmp_path / "foreign"
    shutil.copytree(out, foreign)
    sidecar = json.loads((foreign / "policy.json").read_text())
    sidecar["grid_spec"]["height"] = sidecar["grid_spec"]["width"] = 5
    (foreign / "policy.json").write_text(json.dumps(sidecar))
    assert_clean_error(run_cli("grid", "eval", foreign), 2, "not a dqn state_dict")
    corrupt = tmp_path / "corrupt"
    shutil.copytree(out, corrupt)
    (corrupt / "qnet.pt").write_bytes(b"garbage")
    assert_clean_error(run_cli("grid", "eval", corrupt), 2, "not a dqn state_dict")


def test_retrain_into_same_folder_keeps_old_files_on_error(trained):
    out, _ = trained
    before = (out / "qnet.pt").read_bytes()
    assert_clean_error(run_cli("grid", "train", "--algo", "dqn", "--out", out, "--lr", "-1"), 2, "positive")
    assert (out / "qnet.pt").read_bytes() == before


@pytest.mark.usefixtures("shared_astar")
@pytest.mark.parametrize(
    "algo,budget",
    [
        ("dqn", ["--updates", "40", "--hidden", "16"]),
        ("neat-thesis", ["--generations", "2", "--workers", "1", "--neat-set", "NEAT.pop_size=10"]),
    ],
)
def test_no_test_grids_means_no_test_figure_for_every_learner(tmp_path, algo, budget):
    """One convention: without test grids the result value is null (JSON), empty (CSV) and "—" (tables)."""
    out = tmp_path / algo
    proc = run_cli(
        "grid",
        "train",
        "--algo",
        algo,
        "--out",
        out,
        "--grid-size",
        "5",  # the figures' convention, not the task, is the subject: a smaller task is enough
        "--train-grids",
        "300",
        "--test-grids",
        "0",
        *budget,
        "--no-progress",
        "--json",
    )
    assert proc.returncode == 0, proc.stderr
    test = json.loads(proc.stdout.strip().splitlines()[-1])["metrics"]["test"]
    assert test["grids"] == 0 and test["solved_rate"] is None and test["optimal_rate"] is None
    (line,) = [ln for ln in proc.stdout.splitlines() if ln.startswith("| Result value |")]
    assert [cell.strip() for cell in line.strip("|").split("|")][2] == "—"  # train | test | all
    rows = (out / "curve.csv").read_text().splitlines()
    column = rows[0].split(",").index("solved_rate")
    assert rows[1:] and all(row.split(",")[column] == "" for row in rows[1:])
    evaluated = run_cli("grid", "eval", out, "--split", "test", "--json")
    assert json.loads(evaluated.stdout.strip().splitlines()[-1])["solved_rate"] is None
