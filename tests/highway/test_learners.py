"""The highway learners: each trains a tiny budget and evaluates through the CLI; saved models act as
the trained ones did and load without pickle; same seed, same run; a resumed run equals an
uninterrupted one; bad input is one sentence."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from navtactic.highway.job import HighwayTrainJob
from navtactic.highway.train import train
from navtactic.learn import sb3
from tests.conftest import assert_clean_error, run_cli

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

TINY = {"learning_starts": 30, "batch_size": 16, "buffer_size": 1000, "net_arch": [16, 16]}
TINY_CLI = {
    "sac": TINY,
    "td3": TINY,
    "dqn": TINY | {"actions_per_axis": 3},
    "dqn-meta": TINY,
    "ppo": {"n_steps": 64, "batch_size": 32, "n_epochs": 1, "net_arch": [16, 16]},
    "neat": {"episodes": 1, "validation_episodes": 1, "neat_set": ["NEAT.pop_size=12"]},
}


def sets(options: dict) -> list[str]:
    return [arg for key, value in options.items() for arg in ("--set", f"{key}={json.dumps(value)}")]


@pytest.mark.parametrize("algo", list(TINY_CLI))
def test_each_learner_trains_and_evaluates_through_the_cli(tmp_path, algo):
    out = tmp_path / algo
    budget = "2" if algo == "neat" else "80"
    proc = run_cli(
        "tactical",
        "train",
        "--algo",
        algo,
        "--env",
        "highway-fast",
        "--steps",
        budget,
        "--seed",
        "1",
        "--out",
        out,
        *sets(TINY_CLI[algo]),
        "--json",
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    assert summary["train_seconds"] > 0
    if algo == "neat":  # two generations of one episode per genome
        assert summary["train_steps"] >= 1
    else:  # SB3's steps on one environment: the 80 asked, PPO's in whole rollouts of 64
        assert summary["train_steps"] == (128 if algo == "ppo" else 80)
    sidecar = json.loads((out / "policy.json").read_text())
    assert (sidecar["kind"], sidecar["level"], sidecar["task"]["scenario"]) == (algo, "highway", "highway-fast")
    proc = run_cli("tactical", "eval", out, "--episodes", "2", "--json")
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout.strip().splitlines()[-1])
    assert got["episodes"] == 2 and got["env"] == "highway-fast" and 0 <= got["collision_rate"] <= 1


def test_learners_act_in_their_own_action_types(tmp_path):
    from navtactic.highway.train import resolve_algo

    kinds = {
        algo: resolve_algo(HighwayTrainJob(algo=algo, env="highway-fast", seed=0, out=tmp_path))[2]
        .get("action", {})
        .get("type")
        for algo in ("sac", "dqn", "dqn-meta")
    }
    assert kinds == {"sac": None, "dqn": "DiscreteAction", "dqn-meta": "DiscreteMetaAction"}


@pytest.mark.parametrize("algo", ["SAC", "PPO", "DQN"])
def test_a_rebuilt_policy_acts_exactly_as_the_trained_one(tmp_path, algo):
    """The state_dict and the JSON description rebuild the policy; nothing is unpickled."""
    import gymnasium as gym

    cls = sb3.algorithm_class(algo)
    env = gym.make("CartPole-v1") if algo == "DQN" else gym.make("Pendulum-v1")
    kwargs = {"n_steps": 32, "batch_size": 16} if algo == "PPO" else {"learning_starts": 10, "batch_size": 16}
    model = cls("MlpPolicy", env, seed=3, device="cpu", policy_kwargs={"net_arch": [16, 8]}, **kwargs)
    model.learn(64)
    sb3.save_policy_weights(model.policy, tmp_path)
    description = json.loads(json.dumps(sb3.describe(model, algo, {"net_arch": [16, 8]})))
    rebuilt = sb3.rebuild_policy(tmp_path, description)
    obs = np.random.default_rng(0).normal(size=(50, *env.observation_space.shape)).astype(np.float32)
    assert np.array_equal(model.predict(obs, deterministic=True)[0], rebuilt.predict(obs, deterministic=True)[0])
    with pytest.raises(Exception, match="Weights only load failed|Unsupported"):
        torch.save({"thing": object()}, tmp_path / "evil.pt")
        torch.load(tmp_path / "evil.pt", weights_only=True)  # what rebuild_policy's loader refuses


def test_spaces_round_trip_through_json():
    from gymnasium import spaces

    box = spaces.Box(low=np.array([-1.0, -np.inf]), high=np.array([2.0, np.inf]), dtype=np.float32)
    for space in (box, spaces.Box(-1, 1, (7, 9), np.float32), spaces.Discrete(25)):
        back = sb3.space_from_json(json.loads(json.dumps(sb3.space_to_json(space))))
        assert back == space


def job(out: Path, steps: int, algo: str = "sac", **kw) -> HighwayTrainJob:
    return HighwayTrainJob(
        algo=algo,
        env="highway-fast",
        seed=5,
        out=out,
        steps=steps,
        options=TINY,
        progress=False,
        checkpoint_minutes=0,
        **kw,
    )


def weights(out: Path) -> dict:
    return torch.load(out / "model.pt", weights_only=True)


def same_weights(a: Path, b: Path) -> bool:
    wa, wb = weights(a), weights(b)
    return wa.keys() == wb.keys() and all(torch.equal(wa[k], wb[k]) for k in wa)


def test_same_seed_same_run_other_seed_other_run(tmp_path):
    train(job(tmp_path / "a", 120))
    train(job(tmp_path / "b", 120))
    assert same_weights(tmp_path / "a", tmp_path / "b")
    other = job(tmp_path / "c", 120)
    other.seed = 6
    train(other)
    assert not same_weights(tmp_path / "a", tmp_path / "c")


def test_training_leaves_nothing_in_the_temporary_folder(tmp_path, monkeypatch):
    """SB3's default logger makes a folder in the temporary directory for every run; ours logs nowhere."""
    import tempfile

    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    train(job(tmp_path / "run", 60))
    assert [p.name for p in scratch.iterdir() if p.name.startswith("SB3-")] == []


@pytest.mark.slow  # two trainings on stock highway-env, about 5 s; .ci/run runs it after the suite
def test_a_longer_budget_resumed_from_a_checkpoint_equals_one_run(tmp_path):
    """SAC's updates do not depend on the budget: 150 steps (learning from step 30 on), then resumed to 300, is one
    300-step run."""
    few = {"vehicles_count": 5}  # the resume is the subject, not the traffic: a lighter road
    train(job(tmp_path / "whole", 300, overrides=few))
    train(job(tmp_path / "parts", 150, overrides=few))
    train(job(tmp_path / "parts", 300, resume=True, overrides=few))
    assert same_weights(tmp_path / "whole", tmp_path / "parts")
    curve = json.loads((tmp_path / "parts" / "curve.json").read_text())
    whole = json.loads((tmp_path / "whole" / "curve.json").read_text())
    assert [r["return"] for r in curve] == [r["return"] for r in whole]


@pytest.mark.slow  # two trainings on stock highway-env, about 5 s; .ci/run runs it after the suite
def test_an_interrupted_dqn_run_resumed_equals_the_uninterrupted_one(tmp_path):
    """DQN's exploration follows the budget: stopped early by the clock (as by a kill: the policy
    folder holds the checkpoint of the last episode end), the same command resumed finishes the same run."""
    train(job(tmp_path / "whole", 400, algo="dqn"))
    stopped = job(tmp_path / "parts", 400, algo="dqn", minutes=0.01)
    _, summary = train(stopped)
    assert summary["train_steps"] < 400
    train(job(tmp_path / "parts", 400, algo="dqn", resume=True))
    assert same_weights(tmp_path / "whole", tmp_path / "parts")


def test_a_kill_between_checkpoint_folders_leaves_a_whole_checkpoint(tmp_path):
    out = tmp_path / "run"
    train(job(out, 120))
    (out / "checkpoint").rename(out / "checkpoint.new")  # killed after removing the old, before the rename
    train(job(out, 240, resume=True))
    shutil.rmtree(out / "checkpoint")
    with pytest.raises(Exception, match="no checkpoint"):
        train(job(out, 360, resume=True))


@pytest.mark.parametrize(
    "args,words",
    [
        (["--algo", "a2c", "--env", "highway-fast"], ["unknown highway algorithm", "a2c"]),
        (["--algo", "sac", "--env", "autobahn"], ["unknown highway scenario", "autobahn"]),
        (["--algo", "sac", "--env", "highway-fast", "--steps", "0"], ["--steps", "positive"]),
        (["--algo", "sac", "--env", "highway-fast", "--minutes", "-1"], ["--minutes", "positive"]),
        (
            ["--algo", "sac", "--env", "highway-fast", "--env-set", 'action={"type": "DiscreteMetaAction"}'],
            ["sac needs continuous actions"],
        ),
        (
            ["--algo", "sac", "--env", "highway-fast", "--set", "actions_per_axis=3"],
            ["sac", "does not take", "actions_per_axis"],
        ),
        (["--algo", "dqn", "--env", "highway-fast", "--set", "actions_per_axis=1"], ["actions_per_axis", "at least 2"]),
        (["--algo", "sac", "--env", "highway-fast", "--set", "flux=3"], ["sac does not take the option(s) flux"]),
        (["--algo", "neat", "--env", "highway-fast", "--set", "flux=3"], ["neat does not take", "flux"]),
        (["--algo", "sac", "--env", "highway-fast", "--resume"], ["no checkpoint"]),
    ],
)
def test_train_bad_input_is_one_sentence(tmp_path, args, words):
    assert_clean_error(
        run_cli("tactical", "train", *args, "--steps", "5", "--out", tmp_path / "x")
        if "--steps" not in args
        else run_cli("tactical", "train", *args, "--out", tmp_path / "x"),
        2,
        *words,
    )
    assert not (tmp_path / "x" / "policy.json").exists()


def test_a_folder_with_files_is_not_written_over(tmp_path):
    out = tmp_path / "taken"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert_clean_error(
        run_cli("tactical", "train", "--algo", "sac", "--env", "highway-fast", "--steps", "5", "--out", out),
        2,
        "already holds files",
    )
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


def test_eval_refuses_foreign_and_broken_model_folders(tmp_path):
    grid = tmp_path / "grid"
    grid.mkdir()
    (grid / "policy.json").write_text(json.dumps({"kind": "dqn", "level": "grid", "grid_spec": {}}))
    assert_clean_error(run_cli("tactical", "eval", grid), 2, "grid policy", "not a highway policy")
    model = tmp_path / "sac"
    train(job(model, 40, overrides={"observation": {"vehicles_count": 5}}))
    sidecar = json.loads((model / "policy.json").read_text())
    assert sidecar["task"]["overrides"] == {"observation": {"vehicles_count": 5}}
    sidecar["task"]["overrides"] = {}  # the scenario now gives 7 vehicles' rows, the model reads 5
    (model / "policy.json").write_text(json.dumps(sidecar))
    assert_clean_error(run_cli("tactical", "eval", model, "--episodes", "1"), 2, "observations of shape")
    (model / "model.pt").write_bytes(b"not a torch file")
    assert_clean_error(run_cli("tactical", "eval", model, "--episodes", "1"), 2, "does not hold this model")
    assert_clean_error(run_cli("tactical", "eval", model, "--baseline", "idm"), 2, "either a model folder")
    assert_clean_error(run_cli("tactical", "eval", "--baseline", "idm"), 2, "--baseline needs --env")


def test_gif_of_an_episode(tmp_path):
    from PIL import Image

    path = tmp_path / "idm.gif"
    proc = run_cli("tactical", "eval", "--baseline", "idm", "--env", "highway-fast", "--episodes", "1", "--gif", path)
    assert proc.returncode == 0, proc.stderr
    with Image.open(path) as gif:
        assert gif.n_frames == 151  # 30 s at 5 Hz, and the last state


def test_highway_neat_resumed_equals_uninterrupted(tmp_path):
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
            options={"episodes": 1, "validation_episodes": 1, "checkpoint_every": 1, "neat_set": ["NEAT.pop_size=8"]},
        )

    train_neat(neat_job(tmp_path / "whole", 3))
    train_neat(neat_job(tmp_path / "parts", 2))
    train_neat(neat_job(tmp_path / "parts", 3, resume=True))
    genomes = [json.loads((tmp_path / d / "genome.json").read_text()) for d in ("whole", "parts")]
    assert genomes[0]["connections"] == genomes[1]["connections"] and genomes[0]["nodes"] == genomes[1]["nodes"]
    curves = [json.loads((tmp_path / d / "curve.json").read_text()) for d in ("whole", "parts")]
    assert [r["fitness"] for r in curves[0]] == [r["fitness"] for r in curves[1]] and len(curves[0]) == 3
    assert [r["generation_fitness"] for r in curves[0]] == [r["generation_fitness"] for r in curves[1]]
    populations = [json.loads((tmp_path / d / "checkpoint.json").read_text())["population"] for d in ("whole", "parts")]
    assert populations[0] == populations[1]


def test_a_model_runs_on_its_own_scenario_or_on_another_as_that_one_is(tmp_path):
    from navtactic.highway.evaluation import policy_task
    from navtactic.registry import load_policy

    run = job(tmp_path / "m", 40)
    run.overrides = {"vehicles_count": 5}
    train(run)
    _, sidecar = load_policy(tmp_path / "m", "highway")
    for env in (None, "highway-fast", "navtactic/highway-fast-v0"):
        assert policy_task(sidecar, env) == ("highway-fast", {"vehicles_count": 5})
    assert policy_task(sidecar, "corridor") == ("corridor", {})
    run = job(tmp_path / "d", 40, algo="dqn")  # its quantized actions go with it, the traffic does not
    run.overrides = {"vehicles_count": 5}
    train(run)
    name, overrides = policy_task(load_policy(tmp_path / "d", "highway")[1], "corridor")
    assert name == "corridor" and set(overrides) == {"action"} and overrides["action"]["type"] == "DiscreteAction"


def test_the_corridor_reward_scale_is_its_routes_episode_length(tmp_path):
    from navtactic.highway.scenarios import make_env
    from navtactic.highway.train import resolve_algo

    route = {"route": {"net": "corridor-drop", "from": "ab", "to": "cd"}}
    run = HighwayTrainJob(
        algo="sac",
        env="corridor",
        seed=0,
        out=tmp_path / "c",
        steps=40,
        options=TINY,
        overrides=route,
        progress=False,
        checkpoint_minutes=0,
    )
    _, hyper, _ = resolve_algo(run)
    assert hyper["reward_scale"] == pytest.approx(make_env("corridor", route).duration * 5)
    assert train(run)[1]["train_steps"] >= 40


def test_neat_progress_weight_scales_the_progress_term_only():
    """progress_weight 1 is the tactical return; another weight scales what the drive earned, not the penalties."""
    from navtactic.highway.episode import Episode
    from navtactic.highway.neat import HighwayNeatTask

    rows = [
        Episode(
            seed=0,
            steps=150,
            seconds=30,
            episode_return=0.7,
            progress_m=630,
            mean_speed=21,
            collision=False,
            offroad=False,
            time_limit=True,
        ),
        Episode(
            seed=1,
            steps=40,
            seconds=8,
            episode_return=0.2 - 2.0,
            progress_m=160,
            mean_speed=20,
            collision=True,
            offroad=True,
            time_limit=False,
        ),
    ]
    one = HighwayNeatTask("highway-fast", {}, 3, episodes=1, validation=1, workers=1, simulator="batched")
    two = HighwayNeatTask(
        "highway-fast", {}, 3, episodes=1, validation=1, workers=1, simulator="batched", progress_weight=2.0
    )
    assert one.score(rows) == pytest.approx((0.7 - 1.8) / 2)
    assert two.score(rows) == pytest.approx((1.4 + 0.4 - 2.0) / 2)


def test_neat_progress_weight_must_be_positive(tmp_path):
    assert_clean_error(
        run_cli(
            "tactical",
            "train",
            "--algo",
            "neat",
            "--env",
            "highway-fast",
            "--sim",
            "batched",
            "--steps",
            "1",
            "--set",
            "progress_weight=0",
            "--out",
            str(tmp_path / "run"),
        ),
        2,
        "progress_weight",
        "must be above 0",
    )
