"""``dqn-batched``: the n-step transitions it stores, a resumed run equal to one run, the saved policy acting as the
trained network, the registry's batch inputs, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from navtactic.highway.dqn import _Replay, _store, _Windows, train
from navtactic.highway.job import HighwayTrainJob
from tests.conftest import assert_clean_error, run_cli

TINY = {
    "n_envs": 8,
    "net_arch": [16, 16],
    "buffer_size": 3000,
    "batch_size": 32,
    "learning_starts": 200,
    "target_update_interval": 160,
    "exploration_steps": 600,
}


def job(out: Path, steps: int, **kw) -> HighwayTrainJob:
    options = {**TINY, **kw.pop("options", {})}
    return HighwayTrainJob(
        algo="dqn-batched",
        env="highway-fast",
        seed=3,
        out=out,
        steps=steps,
        options=options,
        progress=False,
        checkpoint_minutes=0,
        simulator="batched",
        **kw,
    )


class _Run:
    """What _store reads and writes of a run: two roads, observations of one number, the n-step windows."""

    def __init__(self, steps: int) -> None:
        self.n, self.inputs = 2, 1
        self.replay = _Replay.empty(50, 1)
        self.windows = _Windows.empty(steps, 2, 1)
        self.obs = np.zeros((2, 1), dtype=np.float32)
        self.returns = np.zeros(2)
        self.ended_returns: list[float] = []
        self.ended_crashes = 0
        self.episodes = 0


def _step(run, t, terminated=(False, False), truncated=(False, False)):
    """Road 0 and 1 act 0 and 1 on observation t, earn t and t + 10, see t + 1 (or a final observation 100 + t)."""
    done = np.array(terminated) | np.array(truncated)
    info = {
        "final_obs": np.array([np.array([[100.0 + t]]) if d else None for d in done], dtype=object),
        "rewards": np.zeros((2, 3)),
        "crashed": np.array(terminated),
    }
    run.obs = np.full((2, 1), float(t), dtype=np.float32)
    nxt = np.full((2, 1), float(t + 1), dtype=np.float32)
    reward = np.array([t, t + 10.0], dtype=np.float32)
    _store(run, np.array([0, 1]), reward, nxt, np.array(terminated), np.array(truncated), info, 0.5)


def test_n_step_transitions_sum_the_discounted_rewards_and_end_with_their_episode():
    run = _Run(steps=3)
    _step(run, 0)
    _step(run, 1)
    assert run.replay.size == 0  # no window is whole yet
    _step(run, 2)
    r = run.replay
    assert r.size == 2 and r.obs[:2, 0].tolist() == [0.0, 0.0] and r.act[:2].tolist() == [0, 1]
    assert r.ret[:2].tolist() == [0 + 0.5 * 1 + 0.25 * 2, 10 + 0.5 * 11 + 0.25 * 12]
    assert r.nxt[:2, 0].tolist() == [3.0, 3.0] and r.discount[:2].tolist() == [0.125, 0.125]
    assert r.ended[:2].tolist() == [0.0, 0.0]
    # step 3: road 0 crashes (its episode ends in itself), road 1 reaches the time limit (it bootstraps)
    _step(run, 3, terminated=(True, False), truncated=(False, True))
    new = slice(2, r.size)
    assert r.size == 2 + 2 * 3  # each road's window of steps 1-3 flushed: three transitions each
    got = sorted(zip(r.act[new], r.obs[new, 0], r.ret[new], r.nxt[new, 0], r.ended[new], r.discount[new], strict=True))
    assert got == [
        (0, 1.0, 1 + 0.5 * 2 + 0.25 * 3, 103.0, 1.0, 0.125),
        (0, 2.0, 2 + 0.5 * 3, 103.0, 1.0, 0.25),
        (0, 3.0, 3.0, 103.0, 1.0, 0.5),
        (1, 1.0, 11 + 0.5 * 12 + 0.25 * 13, 103.0, 0.0, 0.125),
        (1, 2.0, 12 + 0.5 * 13, 103.0, 0.0, 0.25),
        (1, 3.0, 13.0, 103.0, 0.0, 0.5),
    ]
    assert run.windows.length.tolist() == [0, 0] and run.episodes == 2 and run.ended_crashes == 1


def test_one_step_transitions_are_the_steps_themselves():
    run = _Run(steps=1)
    _step(run, 0)
    _step(run, 1, terminated=(False, True))
    r = run.replay
    assert r.size == 4 and r.ret[:4].tolist() == [0.0, 10.0, 1.0, 11.0] and r.discount[:4].tolist() == [0.5] * 4
    assert r.nxt[:4, 0].tolist() == [1.0, 1.0, 2.0, 101.0] and r.ended[:4].tolist() == [0.0, 0.0, 0.0, 1.0]


def test_the_ring_keeps_the_newest_transitions():
    replay = _Replay.empty(4, 1)
    for start in (0, 3):
        values = np.arange(start, start + 3, dtype=np.float32)
        replay.add(values[:, None], values.astype(np.int64), values, values[:, None], values * 0, values * 0 + 1)
    assert replay.size == 4 and sorted(replay.act.tolist()) == [2, 3, 4, 5] and replay.position == 2
    replay.add(*(np.arange(9.0)[:, None] if k in (0, 3) else np.arange(9.0) for k in range(6)))
    assert sorted(replay.ret.tolist()) == [5.0, 6.0, 7.0, 8.0]  # more than it holds at once: the last four


def _weights(folder: Path) -> dict:
    return torch.load(folder / "policy.pt", weights_only=True)


def test_a_run_resumed_from_its_checkpoint_equals_one_run_and_another_seed_differs(tmp_path):
    _, whole = train(job(tmp_path / "whole", 800, options={"n_steps": 2, "double": True}))
    assert whole["train_steps"] == 800 and whole["updates"] == 800 // 8 - 200 // 8 + 1  # one a step from step 200
    train(job(tmp_path / "parts", 400, options={"n_steps": 2, "double": True}))
    _, parts = train(job(tmp_path / "parts", 800, options={"n_steps": 2, "double": True}, resume=True))
    a, b = _weights(tmp_path / "whole"), _weights(tmp_path / "parts")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    curves = [json.loads((tmp_path / d / "curve.json").read_text()) for d in ("whole", "parts")]
    assert curves[0] == curves[1] and whole["train_episodes"] == parts["train_episodes"]
    other = job(tmp_path / "other", 800, options={"n_steps": 2, "double": True})
    other.seed = 4
    train(other)
    c = _weights(tmp_path / "other")
    assert not all(torch.equal(a[k], c[k]) for k in a)


def test_the_saved_policy_acts_as_the_trained_network_and_evaluates_on_its_quantized_actions(tmp_path):
    from navtactic.highway.evaluation import evaluate, policy_task
    from navtactic.registry import load_policy

    policy, _ = train(job(tmp_path / "p", 400))
    again, sidecar = load_policy(tmp_path / "p", "highway")
    shape = tuple(sidecar["model"]["observation_space"]["shape"])
    obs = np.random.default_rng(0).uniform(-1, 1, (20, *shape)).astype(np.float32)
    assert np.array_equal(policy.act(obs), again.act(obs)) and again.act(obs[0]) == again.act(obs)[0]
    scenario, overrides = policy_task(sidecar, None)
    assert overrides["action"] == {"type": "DiscreteAction", "actions_per_axis": 5}
    rows, summary = evaluate(scenario, again, 4, overrides=overrides, simulator="batched")
    assert summary["episodes"] == 4 and all(r.steps > 0 for r in rows)


def test_an_attention_q_network_saves_and_loads_back_as_it_trained(tmp_path):
    from navtactic.registry import load_policy

    policy, _ = train(job(tmp_path / "p", 800, options={"encoder": "attention"}))
    again, sidecar = load_policy(tmp_path / "p", "highway")
    assert sidecar["model"]["encoder"] == "attention" and sidecar["model"]["encoder_layout"]["heads"] == 4
    obs = np.random.default_rng(0).uniform(-1, 1, (20, 7, 9)).astype(np.float32)
    obs[:, :, 0] = obs[:, :, 0] > 0
    assert np.array_equal(policy.act(obs), again.act(obs))


def test_the_batch_runner_keys_its_resolved_options():
    from navtactic.registry import level

    highway = level("highway")
    learner = highway.learner("dqn-batched")
    env = {"scenario": "highway-fast", "settings": {}, "simulator": "batched"}
    resolved = highway.resolve(learner, highway.train_inputs(env, learner, 5000, {"n_steps": 3}, 0))
    assert resolved["options"]["n_steps"] == 3 and resolved["options"]["gamma"] == pytest.approx(0.8**0.2)
    assert resolved["env"]["action"]["type"] == "DiscreteAction" and resolved["steps"] == 5000


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--sim", "stock"], ["batched simulator only"]),
        (["--sim", "batched", "--set", "batch_size=5000", "--set", "buffer_size=100"], ["batch_size", "buffer"]),
        (["--sim", "batched", "--set", "n_steps=0"], ["n_steps"]),
        (["--sim", "batched", "--set", "encoder=transformer"], ["encoder", "deepsets", "transformer"]),
    ],
)
def test_bad_input_is_one_sentence(tmp_path, extra, words):
    args = ["tactical", "train", "--algo", "dqn-batched", "--env", "highway-fast", "--out", str(tmp_path / "o")]
    assert_clean_error(run_cli(*args, "--steps", "100", *extra), 2, *words)
    assert not (tmp_path / "o").exists()
