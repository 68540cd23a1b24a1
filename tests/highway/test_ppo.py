"""ppo-batched: PPO on many roads of the batched simulator at once (navtactic/highway/ppo.py)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from navtactic.errors import CheckpointError
from navtactic.highway.job import HighwayTrainJob
from navtactic.highway.ppo import RunningNorm, headway_shortfall, train, training_reward
from navtactic.registry import load_policy
from tests.conftest import assert_clean_error, run_cli

TINY = {"n_envs": 8, "n_steps": 8, "batch_size": 32, "n_epochs": 2, "net_arch": [16, 16]}
"""64 transitions an update, two minibatches of 32 twice over."""


def job(
    out: Path, steps: int, seed: int = 3, resume: bool = False, overrides: dict | None = None, **options
) -> HighwayTrainJob:
    return HighwayTrainJob(
        algo="ppo-batched",
        env="highway-fast",
        seed=seed,
        out=out,
        steps=steps,
        options={**TINY, **options},
        overrides=dict(overrides or {}),
        progress=False,
        simulator="batched",
        resume=resume,
    )


def weights(folder: Path) -> dict:
    return torch.load(folder / "policy.pt", weights_only=True)


def same_weights(a: Path, b: Path) -> bool:
    wa, wb = weights(a), weights(b)
    return wa.keys() == wb.keys() and all(torch.equal(wa[k], wb[k]) for k in wa)


def test_a_run_saves_a_policy_that_acts_as_it_did_in_training(tmp_path):
    policy, summary = train(job(tmp_path / "run", 128))
    assert summary["train_steps"] == 128 and summary["simulator"] == "batched"
    sidecar = json.loads((tmp_path / "run" / "policy.json").read_text())
    assert sidecar["kind"] == "ppo-batched" and sidecar["config"]["n_envs"] == 8
    assert sidecar["config"]["gamma"] == pytest.approx(0.8**0.2)  # the task's γ: 0.8 a second at 5 Hz
    loaded, _ = load_policy(tmp_path / "run")
    obs = np.random.default_rng(0).uniform(-1, 1, (5, 7, 9)).astype(np.float32)
    a, b = policy.act(obs), loaded.act(obs)
    assert a.shape == (5, 2) and np.array_equal(a, b) and np.abs(a).max() <= 1.0
    assert np.allclose(loaded.act(obs[0]), a[0], atol=1e-6)  # one observation: a matrix-vector product
    # the observation statistics of training are frozen into the saved policy
    state = weights(tmp_path / "run")
    assert not torch.equal(state["obs_mean"], torch.zeros_like(state["obs_mean"]))


def test_an_attention_run_with_extras_saves_a_policy_that_loads_back_as_it_trained(tmp_path):
    lane_gaps = {"observation_extras": ["lane_gaps"]}  # rows beside the attention, not in it
    policy, _ = train(job(tmp_path / "run", 1024, overrides=lane_gaps, encoder="attention"))
    sidecar = json.loads((tmp_path / "run" / "policy.json").read_text())
    model = sidecar["model"]
    assert sidecar["config"]["encoder"] == model["encoder"] == "attention"
    assert model["encoder_layout"]["vehicles"] == 7 and model["encoder_layout"]["extras"] == 3
    loaded, _ = load_policy(tmp_path / "run")
    obs = np.random.default_rng(0).uniform(-1, 1, (5, 10, 9)).astype(np.float32)
    obs[:, :, 0] = obs[:, :, 0] > 0
    a = policy.act(obs)
    assert a.shape == (5, 2) and np.array_equal(a, loaded.act(obs))
    assert any(k.startswith("pi.0.") for k in weights(tmp_path / "run"))  # the encoder's weights were saved


def test_a_policy_saved_before_the_encoder_option_loads_as_the_mlp(tmp_path):
    policy, _ = train(job(tmp_path / "run", 64))
    path = tmp_path / "run" / "policy.json"
    sidecar = json.loads(path.read_text())
    assert sidecar["model"].pop("encoder") == sidecar["config"].pop("encoder") == "mlp"
    path.write_text(json.dumps(sidecar))
    loaded, _ = load_policy(tmp_path / "run")
    obs = np.random.default_rng(0).uniform(-1, 1, (5, 7, 9)).astype(np.float32)
    assert np.array_equal(policy.act(obs), loaded.act(obs))


def test_a_longer_budget_resumed_equals_one_run_and_another_seed_differs(tmp_path):
    _, whole = train(job(tmp_path / "whole", 256))
    train(job(tmp_path / "parts", 128))
    _, summary = train(job(tmp_path / "parts", 256, resume=True))
    assert summary["train_steps"] == 256
    assert same_weights(tmp_path / "whole", tmp_path / "parts")
    curves = [json.loads((tmp_path / d / "curve.json").read_text()) for d in ("whole", "parts")]
    assert curves[0] == curves[1]
    # one row an update of 64 transitions that ended episodes: at most the 4 updates, their episodes the run's
    steps = [row["steps"] for row in curves[0]]
    assert curves[0] and steps == sorted(set(steps)) and set(steps) <= {64, 128, 192, 256}
    assert whole["train_episodes"] == summary["train_episodes"] == sum(row["episodes"] for row in curves[0])
    train(job(tmp_path / "other", 256, seed=4))
    assert not same_weights(tmp_path / "whole", tmp_path / "other")
    with pytest.raises(CheckpointError):
        train(job(tmp_path / "whole", 256, resume=True))  # nothing left to train


def test_the_steering_cost_charges_the_applied_steering_and_changes_what_is_learned(tmp_path):
    reward = np.array([0.01, 0.02, -0.5], dtype=np.float32)
    action = np.array([[0.3, 0.5], [-2.0, -3.0], [0.0, 0.0]], dtype=np.float32)
    assert np.array_equal(training_reward(reward, action, 150.0, 0.0), reward * 150.0)
    charged = training_reward(reward, action, 150.0, 0.2)
    assert np.allclose(charged, reward * 150.0 - 0.2 * np.array([0.5, 1.0, 0.0]))  # clipped as the simulator does
    train(job(tmp_path / "free", 128))
    train(job(tmp_path / "costly", 128, steer_cost=0.5))
    assert not same_weights(tmp_path / "free", tmp_path / "costly")


def test_the_headway_cost_charges_following_closer_than_the_target_and_changes_what_is_learned(tmp_path):
    from navtactic.highway.sim.layout import LANE, LENGTH, X
    from navtactic.highway.sim.simulator import BatchedHighway

    sim = BatchedHighway("highway-fast", 3)
    sim.reset([0, 1, 2])
    for b in range(3):
        e, n = int(sim.ego[b]), int(sim.count[b]) - len(sim.objects)
        others = [v for v in range(n) if v != e]
        sim.f[b, others, X] = sim.f[b, e, X] - 200.0  # everyone far behind ...
        if b < 2:  # ... but one vehicle 10 m (bumper to bumper) ahead in the ego's lane, on roads 0 and 1
            sim.f[b, others[0], X] = sim.f[b, e, X] + 10.0 + LENGTH
            sim.k[b, others[0], LANE] = sim.k[b, e, LANE]
    short = headway_shortfall(sim, np.array([20.0, 5.0, 20.0]), 1.0)
    assert np.allclose(short, [0.5, 0.0, 0.0])  # 0.5 s against 1 s; 2 s; no one ahead
    assert np.allclose(headway_shortfall(sim, np.array([20.0, 5.0, 20.0]), 4.0), [0.875, 0.5, 0.0])
    train(job(tmp_path / "free", 128))
    train(job(tmp_path / "costly", 128, headway_cost=5.0, headway_target=3.0))
    assert not same_weights(tmp_path / "free", tmp_path / "costly")


def test_running_norm_equals_the_statistics_of_everything_seen():
    rng = np.random.default_rng(1)
    parts = [rng.normal(3.0, 2.0, (n, 4)) for n in (10, 300, 7)]
    norm = RunningNorm(4)
    for part in parts:
        norm.update(part)
    seen = np.concatenate(parts)
    assert np.allclose(norm.mean, seen.mean(axis=0), atol=1e-5) and np.allclose(norm.var, seen.var(axis=0), rtol=1e-4)


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--sim", "stock"], ["batched simulator"]),
        (["--sim", "batched", "--set", "batch_size=4096"], ["batch_size", "4096"]),
        (["--sim", "batched", "--set", "n_epochs=0"], ["n_epochs"]),
        (["--sim", "batched", "--set", "encoder=transformer"], ["encoder", "attention", "transformer"]),
    ],
)
def test_bad_input_is_one_sentence(tmp_path, extra, words):
    args = ["tactical", "train", "--algo", "ppo-batched", "--env", "highway-fast", "--steps", "64"]
    args += ["--set", "n_envs=8", "--set", "n_steps=8", *extra, "--out", str(tmp_path / "run")]
    assert_clean_error(run_cli(*args), 2, *words)
    assert not (tmp_path / "run").exists()


def test_the_incident_price_rises_above_its_target_and_falls_below_it_never_under_zero():
    from types import SimpleNamespace

    from navtactic.highway.ppo import _price_incidents

    run = SimpleNamespace(lagrange=0.0, incidents=0.0, km=0.0, opts={"incident_target": 1.0, "lagrange_lr": 0.1})
    _price_incidents(run, 3, 1000.0)  # 3 per 1,000 km against 1: the price rises by 0.1 x (3 - 1)
    assert run.lagrange == pytest.approx(0.2) and (run.incidents, run.km) == (3, 1000.0)
    _price_incidents(run, 0, 1000.0)  # the running rate: 1.5 incidents in 1,500 km, on the target
    assert run.lagrange == pytest.approx(0.2) and (run.incidents, run.km) == (1.5, 1500.0)
    for _ in range(20):  # no incident for long: the price falls to 0 and stays there
        _price_incidents(run, 0, 1000.0)
    assert run.lagrange == 0.0


def test_a_constrained_run_records_its_price_and_resumed_equals_one_run(tmp_path):
    price = {"incident_target": 0.5, "lagrange_lr": 0.5}
    _, whole = train(job(tmp_path / "whole", 256, **price))
    train(job(tmp_path / "parts", 128, **price))
    train(job(tmp_path / "parts", 256, resume=True, **price))
    assert same_weights(tmp_path / "whole", tmp_path / "parts")
    curve = json.loads((tmp_path / "whole" / "curve.json").read_text())
    assert curve == json.loads((tmp_path / "parts" / "curve.json").read_text())
    assert all("incident_price" in row for row in curve) and max(row["incident_price"] for row in curve) > 0
    train(job(tmp_path / "free", 256))  # the same run unpriced learns something else
    assert not same_weights(tmp_path / "whole", tmp_path / "free")
