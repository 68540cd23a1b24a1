"""The grid NEAT learners through the CLI: bad input ends in one sentence with nothing overwritten."""

from __future__ import annotations

import functools
import hashlib
import json
import shutil
from pathlib import Path

import pytest

from navtactic.grid.level import train_grid_policy
from navtactic.grid.neat import grid_config_path
from tests.conftest import assert_clean_error, run_cli

SMALL = [
    "--train-grids",
    "200",
    "--test-grids",
    "100",
    "--workers",
    "1",
    "--neat-set",
    "NEAT.pop_size=12",
    "--no-progress",
]


cli = functools.partial(run_cli, timeout=120)
pytestmark = pytest.mark.usefixtures("shared_astar")


def snapshot(directory: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(directory.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, shared_astar) -> Path:
    from navtactic.grid.job import GridTrainJob

    out = tmp_path_factory.mktemp("cli") / "run"
    train_grid_policy(
        GridTrainJob(
            algo="neat",
            seed=1,
            out=out,
            train_grids=200,
            test_grids=100,
            progress=False,
            options={"generations": 2, "workers": 1, "neat_set": ["NEAT.pop_size=12"]},
        )
    )
    return out


def edited_config(tmp_path: Path, old: str, new: str) -> Path:
    text = grid_config_path("thesis.cfg").read_text()
    assert old in text
    path = tmp_path / "bad.cfg"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    "old,new,words",
    [
        (
            "pop_size              = 150",
            "pop_size              = 150\npopulation_size = 3",
            ["unknown", "population_size"],
        ),
        ("conn_add_prob         = 0.05\n", "", ["missing", "conn_add_prob"]),
        ("num_inputs            = 144", "num_inputs            = 100", ["100 inputs", "144"]),
        ("num_outputs           = 4", "num_outputs           = 3", ["4 outputs"]),
        (
            "weight_init_type      = uniform",
            "weight_init_type      = triangle",
            ["not valid for neat-python"],
        ),
        ("output_activation     = relu", "output_activation     = softmax", ["unknown activation", "softmax"]),
    ],
)
def test_bad_config_is_one_sentence_and_overwrites_nothing(tmp_path, run_dir, old, new, words):
    out = tmp_path / "out"
    shutil.copytree(run_dir, out)
    before = snapshot(out)
    r = cli(
        "grid",
        "train",
        "--algo",
        "neat",
        "--out",
        str(out),
        "--generations",
        "2",
        "--neat-config",
        str(edited_config(tmp_path, old, new)),
        *SMALL,
    )
    assert_clean_error(r, 2, *words)
    assert snapshot(out) == before


def test_corrupt_or_foreign_checkpoint_refused_on_resume(tmp_path, run_dir):
    out = tmp_path / "out"
    shutil.copytree(run_dir, out)
    for content, words in (
        ("{not json", ["not valid JSON"]),
        ('{"format": "something-else"}', ["not a navtactic"]),
        (None, ["checksum"]),
    ):
        if content is None:
            data = json.loads((run_dir / "checkpoint.json").read_text())
            data["config_text"] += "\n# edited after the run\n"  # any change breaks the checksum
            content = json.dumps(data)
        (out / "checkpoint.json").write_text(content)
        before = snapshot(out)
        r = cli(
            "grid",
            "train",
            "--algo",
            "neat",
            "--seed",
            "1",
            "--out",
            str(out),
            "--generations",
            "4",
            "--resume",
            *SMALL,
        )
        assert_clean_error(r, 2, *words)
        assert snapshot(out) == before


def test_corrupt_or_foreign_genome_refused_by_eval(tmp_path, run_dir):
    out = tmp_path / "out"
    shutil.copytree(run_dir, out)
    genome = json.loads((run_dir / "genome.json").read_text())
    genome["connections"][0]["out"] = 999
    for content, words in (
        ("[]", ["not a navtactic NEAT genome"]),
        (json.dumps(genome), ["corrupt", "999"]),
        ('{"format": "navtactic-neat-genome", "version": 1}', ["corrupt"]),
    ):
        (out / "genome.json").write_text(content)
        r = cli("grid", "eval", str(out), "--split", "test", "--json")
        assert_clean_error(r, 2, *words)


def test_zero_generations_and_bad_options(tmp_path, run_dir):
    out = tmp_path / "out"
    shutil.copytree(run_dir, out)
    before = snapshot(out)
    for extra, words in (
        (["--generations", "0"], ["--generations"]),
        (["--encoding", "pixels"], ["encoding"]),
        (["--neat-set", "nonsense"], ["Section.key=value"]),
        (["--neat-set", "GridGenome.no_such_key=1"], ["no_such_key"]),
        (["--neat-set", "GridGenome.weight_mutation=gaussian"], ["weight_mutation", "multineat"]),
    ):
        r = cli("grid", "train", "--algo", "neat", "--out", str(out), *SMALL, *extra)
        assert_clean_error(r, 2, *words)
        assert snapshot(out) == before


def test_resume_under_the_other_neat_learner_is_refused(tmp_path, run_dir):
    out = tmp_path / "out"
    shutil.copytree(run_dir, out)
    before = snapshot(out)
    r = cli(
        "grid",
        "train",
        "--algo",
        "neat-thesis",
        "--seed",
        "1",
        "--out",
        str(out),
        "--generations",
        "4",
        "--resume",
        *SMALL,
    )
    assert_clean_error(r, 2, "another run", "neat")
    assert snapshot(out) == before
