"""The batched learners' observation encoders (navtactic/highway/encoders.py): the order of the other vehicles'
rows and the rows of absent vehicles change nothing, the ego's row, the others' and the extras' do."""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

import numpy as np
import pytest
import torch

from navtactic.highway.dqn import q_network
from navtactic.highway.encoders import Layout, shared_statistics
from navtactic.highway.ppo import ActorCritic, RunningNorm
from navtactic.learn.runscope import torch_run

LAYOUT = Layout(vehicles=7, features=5, extras=3, presence=0)
"""The ego, six other vehicles, three rows of extras (lane_gaps)."""
PRESENT = 5
"""The ego and four others present; the last two vehicle rows absent."""


@pytest.fixture(autouse=True)
def one_thread():
    """Small networks on one thread, as the learners train (torch's settings and generator restored after)."""
    with torch_run(0, 1):
        yield


def observations(seed: int, n: int = 6) -> np.ndarray:
    """``n`` observations (n, rows, features): the present vehicles' rows random with presence 1, the absent
    rows zeros, the extras' rows random."""
    rng = np.random.default_rng(seed)
    obs = rng.uniform(-1, 1, (n, LAYOUT.vehicles + LAYOUT.extras, LAYOUT.features))
    obs[:, :PRESENT, 0] = 1.0
    obs[:, PRESENT : LAYOUT.vehicles] = 0.0
    return obs.astype(np.float32)


@cache
def networks(name: str) -> list[Callable[[torch.Tensor], torch.Tensor]]:
    """The policy and value networks of ppo-batched (normalising by statistics that differ from slot to slot) and
    dqn-batched's Q-network, with the encoder ``name``, as functions of the flattened observation (built once)."""
    torch.manual_seed(0)
    net = ActorCritic(LAYOUT.inputs, 2, [16, 16], 0.0, name, LAYOUT)
    norm = RunningNorm(LAYOUT.inputs)
    rng = np.random.default_rng(1)
    norm.update(rng.normal(rng.uniform(-2, 2, LAYOUT.inputs), rng.uniform(0.1, 3, LAYOUT.inputs), (50, LAYOUT.inputs)))
    net.freeze(norm)
    q = q_network(LAYOUT.inputs, [16, 16], 25, name, LAYOUT)
    return [lambda x: net.pi(net.normalise(x)), lambda x: net.vf(net.normalise(x)), q]


def outputs(name: str, obs: np.ndarray) -> list[np.ndarray]:
    x = torch.from_numpy(obs.reshape(obs.shape[0], -1))
    with torch.no_grad():
        return [f(x).numpy() for f in networks(name)]


def same(a: list[np.ndarray], b: list[np.ndarray]) -> bool:
    """Every network's output the same to float32's rounding (the policy's means are about 0.005: its output layer's
    gain is 0.01)."""
    return all(np.allclose(x, y, rtol=1e-5, atol=1e-8) for x, y in zip(a, b, strict=True))


def differ(a: list[np.ndarray], b: list[np.ndarray]) -> bool:
    """Every network's output changed, beyond float32's rounding, for every observation."""
    return all((np.abs(x - y).max(axis=1) > 1e-6).all() for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("name", ["attention", "deepsets"])
def test_the_order_of_the_other_vehicles_changes_nothing_and_the_ego_the_others_and_the_extras_do(name):
    obs = observations(0)
    before = outputs(name, obs)
    for seed in range(3):  # the other vehicles' rows, absent ones among them, in another order
        order = [0, *(1 + np.random.default_rng(seed).permutation(LAYOUT.vehicles - 1))]
        shuffled = obs.copy()
        shuffled[:, : LAYOUT.vehicles] = obs[:, order]
        assert same(outputs(name, shuffled), before)
    for row in (0, 1, LAYOUT.vehicles):  # the ego's row, another vehicle's, an extra's
        changed = obs.copy()
        changed[:, row, 1:] += 1.0
        assert differ(outputs(name, changed), before), row


@pytest.mark.parametrize("name", ["attention", "deepsets"])
def test_the_rows_of_absent_vehicles_change_nothing(name):
    obs = observations(0)
    before = outputs(name, obs)
    junk = obs.copy()
    junk[:, PRESENT : LAYOUT.vehicles, 1:] = np.random.default_rng(2).uniform(-5, 5, (6, 2, 4))
    assert same(outputs(name, junk), before)
    gone = obs.copy()  # a vehicle present before, absent now: the output changes
    gone[:, PRESENT - 1, 0] = 0.0
    assert differ(outputs(name, gone), before)


def test_the_shared_statistics_pool_the_other_vehicles_slots_and_leave_presence_alone():
    layout = Layout(vehicles=3, features=2, extras=1, presence=0)
    mean = np.array([1.0, 5.0, 0.5, 1.0, 0.5, 3.0, 7.0, 8.0])
    var = np.array([0.0, 4.0, 0.25, 1.0, 0.25, 1.0, 2.0, 3.0])
    m, s = shared_statistics(layout, mean, var)
    assert m.tolist() == [0.0, 5.0, 0.0, 2.0, 0.0, 2.0, 7.0, 8.0]  # the others' x: the mean of 1 and 3
    assert np.allclose(s**2, [1.0, 4.0 + 1e-8, 1.0, 2.0 + 1e-8, 1.0, 2.0 + 1e-8, 2.0 + 1e-8, 3.0 + 1e-8])
    assert s[0] == s[2] == s[4] == 1.0  # presence is not normalised: the mask reads it
