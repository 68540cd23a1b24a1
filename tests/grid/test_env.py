"""The Gymnasium environment of the grid task: Gymnasium's checks, and the batched world's steps."""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium.utils.env_checker import check_env

from navtactic.grid.env import GridEnv


def test_gymnasium_env_passes_check_env():
    env = GridEnv()
    check_env(env, skip_render_check=True)
    made = gymnasium.make("navtactic/Grid-v0")
    obs, info = made.reset(seed=1)
    assert obs.shape == (144,)
    assert 0 <= info["grid"] < 43_472


def test_gym_env_matches_batched_world(world):
    env = GridEnv()
    rng = np.random.default_rng(0)
    for g in rng.integers(len(world), size=50):
        obs, _ = env.reset(options={"grid": int(g)})
        pos, steps = np.array([world.player[g]]), np.array([0])
        assert (obs == world.observe(np.array([g]), pos)[0]).all()
        for _ in range(10):
            a = int(rng.integers(4))
            obs, r, term, trunc, _ = env.step(a)
            pos, r2, t2, tr2, _ = world.step(np.array([g]), pos, np.array([a]), steps)
            steps = steps + 1
            assert r == r2[0] and term == t2[0] and trunc == tr2[0]
            assert (obs == world.observe(np.array([g]), pos)[0]).all()
            if term or trunc:
                break
