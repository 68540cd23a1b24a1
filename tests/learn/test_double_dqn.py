"""Double DQN and n-step returns for the MLP-DQN: the double target is the target network's value of the online
network's choice; both are options of ``dqn`` that reach SB3; at their defaults the training key is the one
policies had before the options existed."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.buffers import NStepReplayBuffer

from navtactic.highway.job import HighwayTrainJob
from navtactic.highway.options import ALGOS, DqnOptions
from navtactic.highway.train import build_model, resolve_algo, train
from navtactic.learn.double_dqn import DoubleDQN

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


class Tiny(gym.Env):
    observation_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    action_space = gym.spaces.Discrete(4)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(3, np.float32), {}

    def step(self, action):
        return self.np_random.uniform(-1, 1, 3).astype(np.float32), 0.0, False, False, {}


def test_the_double_target_values_the_online_choice_with_the_target_network():
    model = DoubleDQN("MlpPolicy", Tiny(), seed=0, device="cpu", learning_starts=0)
    with th.no_grad():  # the target network other than the online one, as between two target updates
        for p in model.q_net_target.parameters():
            p.add_(th.randn_like(p))
    obs = th.as_tensor(np.random.default_rng(0).uniform(-1, 1, (64, 3)), dtype=th.float32)
    with th.no_grad():
        online, target = model.q_net(obs), model.q_net_target(obs)
        got = model.next_values(obs)
    want = target[th.arange(64), online.argmax(dim=1)].reshape(-1, 1)
    assert got.shape == (64, 1) and th.equal(got, want)
    assert (got < target.max(dim=1, keepdim=True).values).any()  # not the plain target's maximum


def test_double_and_n_steps_reach_the_sb3_model(tmp_path):
    job = HighwayTrainJob(algo="dqn", env="highway-fast", seed=0, out=tmp_path, options={"double": True, "n_steps": 3})
    algo, hyper, _ = resolve_algo(job)
    assert (hyper["double"], hyper["n_steps"]) == (True, 3)
    model = build_model(algo, hyper, Tiny(), 0)
    assert type(model) is DoubleDQN
    assert isinstance(model.replay_buffer, NStepReplayBuffer) and model.replay_buffer.n_steps == 3
    _, plain, _ = resolve_algo(HighwayTrainJob(algo="dqn", env="highway-fast", seed=0, out=tmp_path))
    keyed = DqnOptions.keyed(plain)  # as the training key holds them: the policies trained before keep theirs
    assert "double" not in keyed and "n_steps" not in keyed and keyed["net_arch"] == plain["net_arch"]
    assert DqnOptions.keyed(hyper)["double"] is True
    assert type(build_model(ALGOS["dqn"], plain, Tiny(), 0)).__name__ == "DQN"


def test_a_double_n_step_dqn_trains_and_its_policy_loads(tmp_path):
    import json

    from navtactic.highway.train import load

    options = {"learning_starts": 30, "batch_size": 16, "buffer_size": 1000, "net_arch": [16, 16]}
    job = HighwayTrainJob(
        algo="dqn",
        env="highway-fast",
        seed=5,
        out=tmp_path / "p",
        steps=80,
        options=options | {"double": True, "n_steps": 3},
        progress=False,
        checkpoint_minutes=0,
    )
    _, summary = train(job)
    assert summary["train_steps"] >= 80
    policy = load(tmp_path / "p", json.loads((tmp_path / "p" / "policy.json").read_text()))
    action = policy.act(np.zeros((7, 9), np.float32))
    assert 0 <= int(np.asarray(action).ravel()[0]) < 25
