"""The batched simulator as the environments learners use: the gymnasium VectorEnv, the SB3 VecEnv, the
single Env, and the episode runner whose rows equal stock evaluation's (recorded in tests/data/highway;
the ``_live`` tests run highway-env beside it)."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

from navtactic.highway.episode import Episode
from navtactic.highway.evaluation import evaluate, run_episode, summarise
from navtactic.highway.scenarios import make_env
from navtactic.highway.sim.layout import COMPLETED, OBSTACLE
from navtactic.highway.sim.vector import HighwaySimEnv, HighwayVectorEnv, run_episodes, sb3_vec_env
from tests.highway import golden

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning", "ignore::UserWarning")
warnings.filterwarnings("ignore", category=DeprecationWarning)

DROP = golden.DROP


def _check_runner_rows(stock_rows: list[Episode]) -> None:
    seeds = [row.seed for row in stock_rows]
    steady = golden.Steady([0.4, 0.02])
    ours = run_episodes("highway-fast", lambda obs, which: steady.act(obs), seeds, batch=2)
    for row, stock in zip(ours, stock_rows, strict=True):
        assert (row.seed, row.steps, row.collision, row.offroad, row.time_limit) == (
            stock.seed,
            stock.steps,
            stock.collision,
            stock.offroad,
            stock.time_limit,
        )
        assert row.episode_return == pytest.approx(stock.episode_return, abs=1e-9)
        assert row.mean_speed == pytest.approx(stock.mean_speed, abs=1e-9)
        assert row.progress_m == pytest.approx(stock.progress_m, abs=1e-6)
        _check_behaviour(row, stock)


def _check_behaviour(row: Episode, stock: Episode) -> None:
    assert (row.lane_changes, row.overtakes) == (stock.lane_changes, stock.overtakes)
    assert row.lane_change_share == pytest.approx(stock.lane_change_share, abs=1e-12)
    assert (row.mean_headway_s is None) == (stock.mean_headway_s is None)
    if stock.mean_headway_s is not None:
        assert row.mean_headway_s == pytest.approx(stock.mean_headway_s, abs=1e-9)


def test_episode_runner_gives_the_rows_of_stock_evaluation():
    rows = [Episode(**row) for row in golden.load("episodes-highway-fast-steady")["rows"]]
    _check_runner_rows(rows)
    assert sum(r.lane_changes for r in rows) > 0 and sum(r.overtakes for r in rows) > 0  # something to compare
    assert any(r.mean_headway_s is not None for r in rows)


@pytest.mark.slow
def test_episode_runner_gives_the_rows_of_stock_evaluation_live():
    env = make_env("highway-fast")
    _check_runner_rows([run_episode(env, golden.Steady([0.4, 0.02]), seed) for seed in [21, 22, 23, 24, 25]])


def _check_evaluations(rows: list[Episode], summary: dict, overrides: dict) -> None:
    steady = golden.Steady([0.0, 0.0])
    ours, our_summary = evaluate("corridor", steady, 6, seed=3, overrides=overrides, simulator="batched")
    for row, stock in zip(ours, rows, strict=True):
        assert (row.seed, row.steps, row.collision, row.offroad, row.time_limit, row.route_completed) == (
            stock.seed,
            stock.steps,
            stock.collision,
            stock.offroad,
            stock.time_limit,
            stock.route_completed,
        )
        assert row.episode_return == pytest.approx(stock.episode_return, abs=1e-9)
        assert row.progress_m == pytest.approx(stock.progress_m, abs=1e-6)
        _check_behaviour(row, stock)
    assert set(summary) == set(our_summary) and "route_completion_rate" in summary
    for key, value in summary.items():
        assert our_summary[key] == pytest.approx(value, abs=1e-9), key
    assert {r.route_completed for r in rows} == {True, False} and any(r.collision for r in rows)


def test_stock_and_batched_evaluations_of_a_policy_give_the_same_figures():
    stock = golden.load("episodes-corridor-steady")
    rows = [Episode(**row) for row in stock["rows"]]
    _check_evaluations(rows, summarise(rows), stock["overrides"])


@pytest.mark.slow
def test_stock_and_batched_evaluations_of_a_policy_give_the_same_figures_live():
    rows, summary = evaluate("corridor", golden.Steady([0.0, 0.0]), 6, seed=3, overrides=DROP, simulator="stock")
    _check_evaluations(rows, summary, DROP)


def test_same_seed_same_batch_and_autoreset():
    a, b = HighwayVectorEnv("highway-fast", 4), HighwayVectorEnv("highway-fast", 4)
    obs_a, _ = a.reset(seed=7)
    obs_b, _ = b.reset(seed=7)
    np.testing.assert_array_equal(obs_a, obs_b)
    assert a.observation_space.contains(obs_a)
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(60):
        actions = rng.uniform(-1, 1, (4, 2)).astype(np.float32)
        out_a, out_b = a.step(actions), b.step(actions)
        np.testing.assert_array_equal(out_a[0], out_b[0])
        np.testing.assert_array_equal(out_a[1], out_b[1])
        done = out_a[2] | out_a[3]
        if done.any():
            infos = out_a[4]
            np.testing.assert_array_equal(infos["_final_obs"], done)
            assert all(infos["final_obs"][i].shape == obs_a.shape[1:] for i in np.flatnonzero(done))
            ended += int(done.sum())
    assert ended > 0  # random actions crash within 60 steps: the resets were exercised
    other, _ = HighwayVectorEnv("highway-fast", 4).reset(seed=8)
    assert not np.array_equal(other, obs_a)


def test_single_env_passes_gymnasium_and_sb3_checkers():
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = HighwaySimEnv("highway-fast")
    check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=False)


def test_sb3_vec_env_runs_the_batched_simulators_episodes():
    """navtactic's SB3 VecEnv is the batched simulator's episodes from SB3's seeds (``seed(s)``: road i from
    ``s + i``): the same observations, the rewards times ``reward_scale`` (the reward terms in the infos
    unscaled), an episode done where it is terminated or truncated and the next one's first observation in its
    place; ``terminal_observation`` the ended episode's last one; ``TimeLimit.truncated`` exactly for the
    episodes that reached the 20-step limit on the road and uncrashed; ``crashed`` and ``offroad`` the state of
    the simulator's ego (its crash flag; its centre off the road's lanes). The simulator beside it is stepped
    without its own resets; an ended road is reset as the simulator does (its generator goes on)."""
    from stable_baselines3.common.vec_env import VecEnv

    from navtactic.highway.reward import TERMS
    from navtactic.highway.sim.layout import CRASHED, L_WIDTH, L_Y, Y
    from navtactic.highway.sim.simulator import BatchedHighway

    overrides, n, scale = {"duration": 4.0}, 6, 0.25  # 4 s at 5 Hz: a time limit of 20 steps
    vec = sb3_vec_env("highway-fast", n, overrides, reward_scale=scale)
    assert isinstance(vec, VecEnv) and vec.num_envs == n
    assert vec.observation_space == vec.sim.single_observation_space and vec.action_space.shape == (2,)
    sim = BatchedHighway("highway-fast", n, overrides)
    vec.seed(11)
    np.testing.assert_array_equal(vec.reset(), sim.reset([11 + i for i in range(n)]))
    road = (
        float((sim.lt[:, L_Y] - sim.lt[:, L_WIDTH] / 2).min()),
        float((sim.lt[:, L_Y] + sim.lt[:, L_WIDTH] / 2).max()),
    )
    rng = np.random.default_rng(0)
    steps = np.zeros(n, dtype=np.int64)
    ends = {"time limit": 0, "crashed": 0, "offroad": 0, "offroad at the time limit": 0}
    for _ in range(60):
        actions = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        vec.step_async(actions)
        obs, rewards, dones, infos = vec.step_wait()
        last, reward, terminated, truncated, _ = sim.step(actions, autoreset=False)
        steps += 1
        ego = sim.f[np.arange(n), sim.ego]
        crashed = sim.k[np.arange(n), sim.ego, CRASHED] != 0
        offroad = (ego[:, Y] < road[0]) | (ego[:, Y] > road[1])
        assert rewards.dtype == np.float32 and len(infos) == n
        np.testing.assert_array_equal(rewards, reward.astype(np.float32) * np.float32(scale))
        np.testing.assert_array_equal(dones, terminated | truncated)
        for b, info in enumerate(infos):
            assert (info["crashed"], info["offroad"]) == (bool(crashed[b]), bool(offroad[b])), b
            assert set(info["rewards"]) == set(TERMS)
            assert sum(info["rewards"].values()) * scale == pytest.approx(float(rewards[b]), rel=1e-6, abs=1e-7)
            assert dones[b] == (steps[b] == 20 or crashed[b] or offroad[b]), (b, steps[b])
            assert ("terminal_observation" in info) == ("TimeLimit.truncated" in info) == dones[b]
            if dones[b]:
                np.testing.assert_array_equal(info["terminal_observation"], last[b])
                limit = steps[b] == 20 and not crashed[b] and not offroad[b]
                assert info["TimeLimit.truncated"] is bool(limit), (b, steps[b])
                kind = "time limit" if limit else "crashed" if crashed[b] else "offroad"
                ends[kind + (" at the time limit" if kind == "offroad" and steps[b] == 20 else "")] += 1
        done = np.flatnonzero(dones)
        sim.reset_envs(done, [None] * len(done))
        steps[done] = 0
        np.testing.assert_array_equal(obs, sim.observe())
    assert all(ends.values()), ends  # every way an episode ends happened


def test_vector_env_spaces_are_gymnasiums():
    v = HighwayVectorEnv("highway-fast", 3, {"action": {"type": "DiscreteAction", "actions_per_axis": 3}})
    assert isinstance(v.single_action_space, gym.spaces.Discrete) and v.single_action_space.n == 9
    obs, _ = v.reset(seed=0)
    obs, reward, terminated, truncated, _ = v.step(np.array([0, 4, 8]))
    assert obs.shape == (3, 7, 9) and reward.shape == (3,) and terminated.dtype == bool


def test_vector_envs_carry_the_route_fields():
    vec = HighwayVectorEnv("corridor", 2, DROP)
    vec.reset(seed=0)
    _, _, _, _, infos = vec.step(np.zeros((2, 2), dtype=np.float32))
    assert set(infos) >= {"route_completed", "missed_lane", "route_progress"}
    single = HighwaySimEnv("corridor", DROP)
    _, info = single.reset(seed=0)
    assert info["route_progress"] == 0.0 and info["route_completed"] is False
    _, _, _, _, info = single.step(np.zeros(2, dtype=np.float32))
    assert 0 < info["route_progress"] < 1 and isinstance(info["missed_lane"], bool)
    assert single.sim.k[0, single.sim.count[0] - 1, 2] == OBSTACLE and single.sim.route[0, COMPLETED] == 0


def test_sb3_vec_env_marks_the_time_limit_and_the_last_observation_as_the_gymnasium_one():
    """SB3 reads ``TimeLimit.truncated`` to bootstrap at a time limit and ``terminal_observation`` for the
    last state: both as the gymnasium vector environment's truncation and final observation say."""
    overrides = {"duration": 4.0}  # 20 steps: some episodes end by the time limit, some in a crash
    vec, gym_vec = sb3_vec_env("highway-fast", 6, overrides), HighwayVectorEnv("highway-fast", 6, overrides)
    vec.seed(0)
    vec.reset()
    gym_vec.reset(seed=0)
    rng = np.random.default_rng(0)
    kinds = set()
    for _ in range(60):
        actions = rng.uniform(-1, 1, (6, 2)).astype(np.float32)
        vec.step_async(actions)
        _, _, dones, infos = vec.step_wait()
        _, _, terminated, truncated, gym_infos = gym_vec.step(actions)
        np.testing.assert_array_equal(dones, terminated | truncated)
        for b in np.flatnonzero(dones):
            assert infos[b]["TimeLimit.truncated"] == bool(truncated[b] and not terminated[b])
            np.testing.assert_array_equal(infos[b]["terminal_observation"], gym_infos["final_obs"][b])
            kinds.add(infos[b]["TimeLimit.truncated"])
    assert kinds == {True, False}
