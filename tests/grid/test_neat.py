"""NEAT on the grid end to end: fitness improves, same seed same run, JSON round trip, kill and resume,
the encodings, each learner's shipped config."""

from __future__ import annotations

import functools
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import neat
import numpy as np
import pytest

from navtactic.errors import NavtacticError
from navtactic.grid.job import GridTrainJob
from navtactic.grid.level import evaluate_policy_dir, fit_grid_policy, train_grid_policy
from navtactic.grid.neat import _sample, grid_config_path
from navtactic.learn.neat import genome_io
from navtactic.learn.neat.config import config_text, load_config
from navtactic.registry import load_policy
from tests.conftest import ROOT, run_cli
from tests.learn.neat.conftest import neat_python_view

SMALL = ["--train-grids", "300", "--test-grids", "200", "--workers", "1", "--neat-set", "NEAT.pop_size=24"]


def small_job(out: Path, seed: int = 3, generations: int = 6, algo: str = "neat", **options) -> GridTrainJob:
    return GridTrainJob(
        algo=algo,
        seed=seed,
        out=out,
        train_grids=300,
        test_grids=200,
        progress=False,
        options={"generations": generations, "workers": 1, "neat_set": ["NEAT.pop_size=24"], **options},
    )


cli = functools.partial(run_cli, timeout=120)


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> tuple[Path, dict, object]:
    """A small neat-thesis run: its folder, its summary and the trained policy as it was in memory."""
    out = tmp_path_factory.mktemp("neat") / "run"
    policy, summary = fit_grid_policy(small_job(out, generations=8, algo="neat-thesis"))
    return out, summary, policy


@pytest.fixture(scope="module")
def neat_runs(tmp_path_factory) -> dict[str, tuple[Path, dict]]:
    """Small runs of ``neat`` as it ships (fast.cfg, the egocentric encoding), 4 generations: ``a`` and ``b``
    of seed 7, ``c`` of seed 8; folder and summary of each, for the tests that only read them."""
    root = tmp_path_factory.mktemp("neat-runs")
    return {
        name: (root / name, train_grid_policy(small_job(root / name, seed=seed, generations=4)))
        for name, seed in (("a", 7), ("b", 7), ("c", 8))
    }


def csv_rows(path: Path) -> list[dict]:
    import csv

    with path.open() as f:
        return list(csv.DictReader(f))


def test_fitness_improves_over_a_few_generations(trained):
    out, summary, _ = trained
    curve = [row for row in csv_rows(out / "curve.csv")]
    assert len(curve) == 8 and summary["generations"] == 8
    assert float(curve[-1]["fitness"]) > float(curve[0]["fitness"])
    for name in (
        "genome.json",
        "network.png",
        "layers.png",
        "structure.json",
        "training.png",
        "checkpoint.json",
    ):
        assert (out / name).is_file(), name


def test_json_genome_round_trip_gives_identical_evaluation(trained, world):
    out, summary, in_memory = trained
    metrics, sidecar = evaluate_policy_dir(out, "test")
    assert sidecar["kind"] == "neat-thesis"
    assert metrics.to_dict() == summary["metrics"]["test"]
    r = cli("grid", "eval", str(out), "--split", "all", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["solved_rate"] == summary["metrics"]["all"]["solved_rate"]
    # the loaded policy acts exactly like the trained policy that was in memory, and both like
    # neat-python's own network of the run's best genome (from the checkpoint)
    policy, _ = load_policy(out)
    grids = np.arange(0, len(world), 50)
    obs = world.observe(grids, world.player[grids])
    structure = json.loads((out / "structure.json").read_text())
    assert structure["links"] == summary["best_links"]
    loaded = policy.act(obs)
    assert np.array_equal(loaded, in_memory.act(obs))
    assert len(np.unique(loaded)) > 1  # not a constant policy: the comparisons can tell genomes apart
    config = load_config(out / "neat.cfg", 144)
    best = json.loads((out / "checkpoint.json").read_text())["best_genome"]
    genome = genome_io.genome_from_dict(best, config.genome_type, config.genome_config)
    ff = neat.nn.FeedForwardNetwork.create(neat_python_view(genome), config)
    inputs = policy.encoding().from_obs(obs)  # neat-thesis's encoding: the wall layer without the border
    assert inputs.sum() < obs.sum()
    assert np.array_equal(loaded, [int(np.argmax(ff.activate(x.tolist()))) for x in inputs])


def test_same_seed_same_result(neat_runs):
    (_, a), (_, b), _ = neat_runs.values()
    ga, gb, gc = ((out / "genome.json").read_text() for out, _ in neat_runs.values())
    assert ga == gb and a["metrics"] == b["metrics"]
    assert ga != gc


@pytest.mark.slow  # a training killed in a fresh process and resumed there: about 10 s; .ci/run runs it
def test_killed_run_resumes_with_its_generation_count_and_best(tmp_path):
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "navtactic",
            "grid",
            "train",
            "--algo",
            "neat",
            "--seed",
            "5",
            "--out",
            str(out),
            "--generations",
            "200",
            "--checkpoint-every",
            "2",
            "--no-progress",
            *SMALL,
        ],
        env=env,
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    ckpt = out / "checkpoint.json"
    deadline = time.time() + 90
    while not ckpt.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert ckpt.exists(), proc.stderr.read().decode()
    saved = json.loads(ckpt.read_text())
    done = saved["generation"]
    assert done >= 2 and len(saved["curve"]) == done
    total = done + 2
    r = cli(
        "grid",
        "train",
        "--algo",
        "neat",
        "--seed",
        "5",
        "--out",
        str(out),
        "--generations",
        str(total),
        "--resume",
        "--json",
        "--no-progress",
        *SMALL,
    )
    assert r.returncode == 0, r.stderr
    resumed = json.loads(r.stdout.strip().splitlines()[-1])
    assert resumed["generations"] == total and resumed["resumed"] is True
    assert resumed["best_fitness"] >= saved["best_genome"]["fitness"]
    # an uninterrupted run of the same seed goes exactly the same way
    full = train_grid_policy(small_job(tmp_path / "full", seed=5, generations=total))
    assert full["best_fitness"] == resumed["best_fitness"]
    drop_time = lambda rows: [{k: v for k, v in row.items() if k != "seconds"} for row in rows]  # noqa: E731
    assert drop_time(csv_rows(tmp_path / "full" / "curve.csv")) == drop_time(csv_rows(out / "curve.csv"))


def test_compact_encoding_and_weights_first(tmp_path):
    out = tmp_path / "compact"
    summary = train_grid_policy(small_job(out, generations=3, encoding="compact", weights_first=2))
    genome = json.loads((out / "genome.json").read_text())
    assert genome["num_inputs"] == 16 and genome["encoding"] == "compact"
    rows = csv_rows(out / "curve.csv")
    # the populations of generations 1-3 come from weight-only reproduction: 16 x 4 links, no hidden nodes
    assert all(r["nodes"] == "4" and r["links"] == "64" for r in rows)
    population = json.loads((out / "checkpoint.json").read_text())["population"]
    assert any(len(g["nodes"]) > 4 for g in population), "topology did not grow after the weight-only phase"
    metrics, _ = evaluate_policy_dir(out, "test")
    assert metrics.to_dict() == summary["metrics"]["test"]


def test_ego_encoding_policy_evaluates_as_it_trained(neat_runs):
    out, summary = neat_runs["a"]  # neat's encoding is the egocentric one
    genome = json.loads((out / "genome.json").read_text())
    assert genome["num_inputs"] == 144 and genome["encoding"] == "ego"
    # the loaded policy acts on the world's observations (Encoding.from_obs); training used the kernel
    for split in ("train", "test"):
        metrics, _ = evaluate_policy_dir(out, split)
        assert metrics.to_dict() == summary["metrics"][split]
    rows = csv_rows(out / "curve.csv")
    assert float(rows[-1]["fitness"]) > float(rows[0]["fitness"])


def test_train_sample_judges_on_a_seeded_subset_and_the_best_on_all_grids(tmp_path):
    a = _sample(3, 5, 300, 100)
    assert len(a) == 100 and len(set(a.tolist())) == 100 and (np.diff(a) > 0).all()
    assert (a == _sample(3, 5, 300, 100)).all() and not (a == _sample(3, 6, 300, 100)).all()
    assert _sample(3, 5, 300, 0) is None and _sample(3, 5, 300, 300) is None
    out = tmp_path / "sample"
    summary = train_grid_policy(small_job(out, generations=3, train_sample=100))
    rows = csv_rows(out / "curve.csv")
    assert len(rows) == 3 and all("sample_fitness" in r for r in rows)
    # the run's best genome carries its fitness on all 300 training grids, as the curve's best row does
    assert summary["best_fitness"] == pytest.approx(max(float(r["fitness"]) for r in rows))
    with pytest.raises(NavtacticError, match="train_sample must be at least 0"):
        train_grid_policy(small_job(tmp_path / "bad", generations=1, train_sample=-1))


def test_each_neat_learner_starts_from_its_shipped_config(neat_runs, trained, tmp_path):
    setups = (
        ("neat", "fast.cfg", "ego", 1500, neat_runs["a"][0]),
        ("neat-thesis", "thesis.cfg", "items", 0, trained[0]),
    )
    for algo, shipped, encoding, sample, out in setups:
        expected = config_text(load_config(grid_config_path(shipped), 144, {"NEAT": {"pop_size": "24"}}))
        assert (out / "neat.cfg").read_text() == expected, algo
        sidecar = json.loads((out / "policy.json").read_text())
        assert sidecar["kind"] == algo
        assert (sidecar["config"]["encoding"], sidecar["config"]["train_sample"]) == (encoding, sample)
    fast = load_config(grid_config_path("fast.cfg"), 144)
    assert fast.reproduction_config.one_mutation_per_baby and fast.species_set_config.matrix_distances
    # an explicit config file is kept as its path (text, so checkpoints stay JSON)
    given = ROOT / "navtactic" / "grid" / "data" / "thesis.cfg"
    train_grid_policy(small_job(tmp_path / "given", generations=1, neat_config=given))
    assert json.loads((tmp_path / "given" / "checkpoint.json").read_text())["options"]["neat_config"] == str(given)


def test_resume_after_the_last_checkpoint_finishes_the_run(trained, tmp_path):
    """Killed after its final checkpoint but before the policy was written: --resume writes it from
    the checkpoint (no generation more, the same best genome), as the sweep relies on."""
    done, first, _ = trained
    out = shutil.copytree(done, tmp_path / "run")
    genome = (out / "genome.json").read_text()
    for name in ("policy.json", "genome.json"):
        (out / name).unlink()
    again = train_grid_policy(replace(small_job(out, generations=8, algo="neat-thesis"), resume=True))
    assert again["generations"] == 8 and again["resumed"] is True
    assert (out / "genome.json").read_text() == genome and again["metrics"] == first["metrics"]
