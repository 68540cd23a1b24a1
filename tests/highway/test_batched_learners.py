"""Learners on the batched simulator: the same fitness as on highway-env, resumable runs, evaluation, bad input."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch

from navtactic.highway.job import HighwayTrainJob
from navtactic.highway.train import train
from tests.conftest import assert_clean_error, run_cli

warnings.filterwarnings("ignore", category=DeprecationWarning)
TINY = {"learning_starts": 40, "batch_size": 16, "buffer_size": 2000, "net_arch": [16, 16], "n_envs": 4}


def job(out: Path, steps: int, **kw) -> HighwayTrainJob:
    return HighwayTrainJob(
        algo="sac",
        env="highway-fast",
        seed=5,
        out=out,
        steps=steps,
        options=dict(TINY),
        progress=False,
        checkpoint_minutes=0,
        simulator="batched",
        **kw,
    )


def same_weights(a: Path, b: Path) -> bool:
    wa, wb = (torch.load(p / "model.pt", weights_only=True) for p in (a, b))
    return wa.keys() == wb.keys() and all(torch.equal(wa[k], wb[k]) for k in wa)


def test_sac_on_the_batched_simulator_resumed_equals_one_run(tmp_path):
    _, summary = train(job(tmp_path / "whole", 400))
    assert summary["simulator"] == "batched" and summary["train_steps"] == 400
    train(job(tmp_path / "parts", 200))
    _, parts = train(job(tmp_path / "parts", 400, resume=True))
    assert same_weights(tmp_path / "whole", tmp_path / "parts")
    curves = [json.loads((tmp_path / d / "curve.json").read_text()) for d in ("whole", "parts")]
    # the curve has a row for each episode that ended; the summary counts them, the resumed run's too
    assert summary["train_episodes"] == parts["train_episodes"] == len(curves[0]) > 0
    assert [row["steps"] for row in curves[0]] == sorted(row["steps"] for row in curves[0])
    assert curves[0][-1]["steps"] <= 400
    assert curves[0] == [{**r, "seconds": curves[0][i]["seconds"]} for i, r in enumerate(curves[1])]
    other = job(tmp_path / "other", 400)
    other.seed = 6
    train(other)
    assert not same_weights(tmp_path / "whole", tmp_path / "other")


def test_neat_fitness_on_the_batched_simulator_equals_highway_envs():
    """The same genomes on the same episodes: the same returns on both simulators."""
    from navtactic.highway.neat import HighwayNeatTask
    from navtactic.learn.neat.evaluator import net_from_dict

    rng = np.random.default_rng(0)
    nets = []
    for _ in range(4):
        nodes = [
            {"key": o, "bias": float(rng.normal(0, 0.3)), "response": 1.0, "activation": "tanh", "aggregation": "sum"}
            for o in range(2)
        ]
        links = [
            {"in": -i, "out": o, "weight": float(rng.normal(0, 0.3)), "enabled": True}
            for i in range(1, 64)
            for o in range(2)
        ]
        nets.append(net_from_dict({"num_inputs": 63, "nodes": nodes, "connections": links}, 2))
    stock = HighwayNeatTask("highway-fast", {}, 3, episodes=2, validation=1, workers=1)
    batched = HighwayNeatTask("highway-fast", {}, 3, episodes=2, validation=1, workers=1, simulator="batched")
    a, b = stock.fitness(nets, 4), batched.fitness(nets, 4)
    assert np.abs(np.array(a) - np.array(b)).max() <= 1e-9
    assert stock.steps == batched.steps > 0
    assert len(set(np.round(a, 6))) > 1  # the nets drive differently, so equal fitness is no accident


def test_neat_on_the_batched_simulator_resumed_equals_uninterrupted(tmp_path):
    from navtactic.highway.neat import train_neat

    def neat_job(out: Path, generations: int, resume: bool = False) -> HighwayTrainJob:
        return HighwayTrainJob(
            algo="neat",
            env="highway-fast",
            seed=2,
            out=out,
            steps=generations,
            progress=False,
            resume=resume,
            simulator="batched",
            options={"episodes": 4, "validation_episodes": 4, "checkpoint_every": 1, "neat_set": ["NEAT.pop_size=8"]},
        )

    _, summary = train_neat(neat_job(tmp_path / "whole", 3))
    assert summary["simulator"] == "batched"
    train_neat(neat_job(tmp_path / "parts", 2))
    train_neat(neat_job(tmp_path / "parts", 3, resume=True))
    curves = [json.loads((tmp_path / d / "curve.json").read_text()) for d in ("whole", "parts")]
    assert [r["fitness"] for r in curves[0]] == [r["fitness"] for r in curves[1]] and len(curves[0]) == 3
    genomes = [json.loads((tmp_path / d / "genome.json").read_text()) for d in ("whole", "parts")]
    assert genomes[0]["connections"] == genomes[1]["connections"]


@pytest.mark.parametrize("algo", ["sac", "dqn-meta"])
def test_eval_on_the_batched_simulator_gives_highway_envs_figures(tmp_path, algo):
    """A policy trained on the batched simulator scores the same there as on highway-env: continuous
    actions, and highway-env's meta-actions (its MDPVehicle ego)."""
    out = tmp_path / algo
    if algo == "sac":
        train(job(out, 100))
    else:
        train(
            HighwayTrainJob(
                algo="dqn-meta",
                env="highway-fast",
                seed=5,
                out=out,
                steps=100,
                progress=False,
                options={"learning_starts": 20, "buffer_size": 500, "n_envs": 4},
                simulator="batched",
            )
        )
    figures = []
    for sim in ("stock", "batched"):
        proc = run_cli("tactical", "eval", out, "--episodes", "4", "--sim", sim, "--json")
        assert proc.returncode == 0, proc.stderr
        figures.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    assert figures[1]["simulator"] == "batched"
    for key in ("collision_rate", "offroad_rate", "mean_speed", "mean_return", "mean_progress_m"):
        assert figures[0][key] == pytest.approx(figures[1][key], abs=1e-6), key


@pytest.mark.parametrize(
    "args,words",
    [
        (["train", "--algo", "sac", "--env", "merge", "--sim", "batched", "--steps", "10"], ["batched simulator"]),
        (["train", "--algo", "sac", "--env", "highway-fast", "--sim", "warp", "--steps", "10"], ["simulator", "warp"]),
        (
            ["train", "--algo", "sac", "--env", "highway-fast", "--set", "n_envs=4", "--steps", "10"],
            ["n_envs", "batched"],
        ),
        (["train", "--algo", "neat", "--env", "merge", "--sim", "batched", "--steps", "1"], ["batched simulator"]),
        (["eval", "--baseline", "lane", "--env", "highway-fast", "--sim", "batched"], ["stock"]),
    ],
)
def test_batched_bad_input_is_one_sentence(tmp_path, args, words):
    if args[0] == "train":
        args = [*args, "--out", str(tmp_path / "run")]
    assert_clean_error(run_cli("tactical", *args), 2, *words)


def test_neat_minutes_count_the_training_time_before_a_resume(tmp_path):
    """A resumed run's --minutes is its whole training time: one already spent trains no further generation."""
    from navtactic.highway.neat import train_neat

    def neat_job(generations: int, minutes: float | None = None, resume: bool = False) -> HighwayTrainJob:
        return HighwayTrainJob(
            algo="neat",
            env="highway-fast",
            seed=1,
            out=tmp_path / "run",
            steps=generations,
            minutes=minutes,
            progress=False,
            resume=resume,
            simulator="batched",
            options={"episodes": 2, "validation_episodes": 2, "neat_set": ["NEAT.pop_size=6"]},
        )

    train_neat(neat_job(2))
    _, summary = train_neat(neat_job(10, minutes=1e-4, resume=True))
    assert summary["generations"] == 2
