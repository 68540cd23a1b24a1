"""The batched simulator against stock highway-env: initial states, whole trajectories, the interfaces."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

from navtactic.errors import NavtacticError
from navtactic.highway.bench import compare_batched
from navtactic.highway.evaluation import run_episode
from navtactic.highway.scenarios import make_env
from navtactic.highway.sim.layout import (
    CRASHED,
    DELTA,
    HEADING,
    LANE,
    SPEED,
    TARGET_LANE,
    TARGET_SPEED,
    TIMER,
    X,
    Y,
)
from navtactic.highway.sim.simulator import BatchedHighway
from navtactic.highway.sim.vector import HighwaySimEnv, HighwayVectorEnv, run_episodes, sb3_vec_env

warnings.filterwarnings("ignore", category=DeprecationWarning)


def _ks_pvalue(a, b) -> float:
    """Two-sample Kolmogorov-Smirnov test, asymptotic p-value (Numerical Recipes' form)."""
    a, b = np.sort(a), np.sort(b)
    grid = np.concatenate([a, b])
    d = np.abs(np.searchsorted(a, grid, side="right") / len(a) - np.searchsorted(b, grid, side="right") / len(b)).max()
    ne = len(a) * len(b) / (len(a) + len(b))
    lam = (np.sqrt(ne) + 0.12 + 0.11 / np.sqrt(ne)) * d
    k = np.arange(1, 101)
    return float(np.clip(2 * np.sum((-1.0) ** (k - 1) * np.exp(-2 * k**2 * lam**2)), 0.0, 1.0))


def _stock_state(env) -> dict:
    vehicles = env.unwrapped.road.vehicles
    return {
        "position": np.array([v.position for v in vehicles]),
        "speed": np.array([v.speed for v in vehicles]),
        "heading": np.array([v.heading for v in vehicles]),
        "lane": np.array([v.lane_index[2] for v in vehicles]),
        "target_lane": np.array([getattr(v, "target_lane_index", v.lane_index)[2] for v in vehicles]),
        "target_speed": np.array([getattr(v, "target_speed", 0.0) for v in vehicles]),
        "timer": np.array([getattr(v, "timer", 0.0) for v in vehicles]),
        "delta": np.array([getattr(v, "DELTA", 0.0) if hasattr(v, "timer") else 0.0 for v in vehicles]),
        "ego": vehicles.index(env.unwrapped.vehicle),
    }


def _sim_state(sim: BatchedHighway, b: int = 0) -> dict:
    n = sim.count[b]
    f, k = sim.f[b, :n], sim.k[b, :n]
    return {
        "position": f[:, [X, Y]],
        "speed": f[:, SPEED],
        "heading": f[:, HEADING],
        "lane": k[:, LANE],
        "target_lane": k[:, TARGET_LANE],
        "target_speed": f[:, TARGET_SPEED],
        "timer": f[:, TIMER],
        "delta": f[:, DELTA],
        "ego": int(sim.ego[b]),
    }


@pytest.mark.parametrize(
    "name,overrides",
    [
        ("highway-fast", None),
        ("highway", None),
        ("highway-fast", {"action": {"type": "DiscreteMetaAction", "target_speeds": [10, 18, 26, 34]}}),
    ],
)
def test_reset_draws_highway_envs_initial_state_exactly(name, overrides):
    env = make_env(name, overrides)
    sim = BatchedHighway(name, 3, overrides)
    sim.reset([11, 12, 13])
    for b, seed in enumerate([11, 12, 13]):
        env.reset(seed=seed)
        ours, stock = _sim_state(sim, b), _stock_state(env)
        assert ours["ego"] == stock["ego"]
        for key in ("position", "speed", "heading", "lane", "target_lane", "target_speed", "timer", "delta"):
            np.testing.assert_array_equal(ours[key], stock[key], err_msg=key)
    # the next episode of each environment follows the stock environment's next reset
    sim.reset_envs([2], [None])
    env.reset()
    for key in ("position", "speed", "timer", "delta"):
        np.testing.assert_array_equal(_sim_state(sim, 2)[key], _stock_state(env)[key], err_msg=key)


def test_initial_states_follow_highway_envs_distribution():
    """Over many resets with other seeds: the same vehicle counts, gaps and speeds as stock highway-env."""
    env = make_env("highway-fast")
    sim = BatchedHighway("highway-fast", 120)
    sim.reset(5_000)
    ours = [_sim_state(sim, b) for b in range(sim.num_envs)]
    stock = []
    for seed in range(120):
        env.reset(seed=seed)
        stock.append(_stock_state(env))

    def gaps(states):
        out = []
        for s in states:
            x = np.sort(s["position"][:, 0])
            out += list(np.diff(x))
        return out

    for pick in (lambda s: list(s["speed"]), lambda s: [s["position"][s["ego"], 0]]):
        a = [v for s in ours for v in pick(s)]
        b = [v for s in stock for v in pick(s)]
        assert _ks_pvalue(a, b) > 1e-3
    assert _ks_pvalue(gaps(ours), gaps(stock)) > 1e-3
    lanes = [
        np.bincount(np.concatenate([s["lane"] for s in states]), minlength=3) / (21 * 120) for states in (ours, stock)
    ]
    assert np.abs(lanes[0] - lanes[1]).max() < 0.05
    assert {len(s["speed"]) for s in ours} == {len(s["speed"]) for s in stock} == {21}


@pytest.mark.parametrize(
    "name,actions,episodes,steps",
    [
        ("highway-fast", "idm", 1, 150),
        pytest.param("highway-fast", "idm", 3, 150, marks=pytest.mark.slow),  # 50 s: IDM+MOBIL drives stock slowly
        ("highway-fast", "random", 6, 150),
        ("highway", "idm", 1, 60),
        ("highway", "random", 2, 60),
    ],
)
def test_trajectories_equal_stock_highway_env(name, actions, episodes, steps):
    r = compare_batched(name, episodes, steps, actions)
    assert r["steps"] >= episodes * 5
    assert r["first_event_difference_at_step"] is None
    assert r["max_position_diff_m"] <= 1e-6 and r["max_observation_diff"] <= 1e-5


META = {"action": {"type": "DiscreteMetaAction"}, "policy_frequency": 1}
"""dqn-meta's action and frequency: highway-env's MDPVehicle changing lanes and target speeds at 1 Hz."""


@pytest.mark.parametrize(
    "name,overrides,episodes",
    [
        ("highway-fast", META, 8),
        ("highway-fast", {**META, "policy_frequency": 5}, 4),
        ("highway", {"action": {"type": "DiscreteMetaAction", "target_speeds": [15, 20, 25, 30]}}, 2),
        ("highway-fast", {"action": {"type": "DiscreteMetaAction", "lateral": False}}, 2),
    ],
)
def test_meta_actions_equal_stock_highway_env(name, overrides, episodes):
    r = compare_batched(name, episodes, 40, "random", overrides, first_seed=10)
    assert r["steps"] >= episodes * 5
    assert r["first_event_difference_at_step"] is None
    assert r["max_position_diff_m"] <= 1e-6 and r["max_observation_diff"] <= 1e-5


def test_meta_action_ego_copied_out_of_highway_env_steps_on_equally():
    """A meta-action ego in mid-manoeuvre (a lane change, a new target speed) goes on as highway-env's."""
    overrides = {**META, "policy_frequency": 5}
    env = make_env("highway-fast", overrides)
    env.reset(seed=4)
    for action in (3, 0, 1):  # faster, then left: the copy is taken during the lane change
        env.step(action)
    ego = env.unwrapped.vehicle
    assert ego.lane_index != ego.target_lane_index and ego.target_speed == 30
    sim = BatchedHighway("highway-fast", 1, overrides)
    sim.reset([0])
    sim.copy_from_env(0, env)
    rng = np.random.default_rng(4)
    for _ in range(25):
        action = int(rng.choice(5, p=[0.1, 0.6, 0.1, 0.1, 0.1]))
        _, reward, terminated, truncated, _ = env.step(action)
        _, sim_reward, sim_terminated, _, _ = sim.step(np.array([action]), autoreset=False)
        stock, ours = _stock_state(env), _sim_state(sim)
        assert np.abs(stock["position"] - ours["position"]).max() <= 1e-6
        np.testing.assert_array_equal(stock["target_lane"], ours["target_lane"])
        assert env.unwrapped.vehicle.target_speed == sim.f[0, sim.ego[0], TARGET_SPEED]
        assert abs(reward - sim_reward[0]) < 1e-9 and terminated == sim_terminated[0]
        if terminated or truncated:
            break


def test_quantized_actions_equal_stock_highway_env():
    overrides = {"action": {"type": "DiscreteAction", "actions_per_axis": 5}}
    r = compare_batched("highway-fast", 4, 80, "random", overrides)
    assert r["first_event_difference_at_step"] is None and r["max_position_diff_m"] <= 1e-6


def test_state_copied_out_of_highway_env_steps_on_equally():
    """From a highway-env road in mid-episode (crashes and lane changes under way), the same trajectory."""
    env = make_env("highway", {"vehicles_count": 30})
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    for _ in range(12):
        env.step(rng.uniform(-0.3, 0.3, 2).astype(np.float32))
    sim = BatchedHighway("highway", 1, {"vehicles_count": 30})
    sim.reset([0])
    sim.copy_from_env(0, env)
    changing = 0
    for _ in range(30):
        action = rng.uniform(-0.3, 0.3, 2).astype(np.float32)
        _, reward, terminated, truncated, _ = env.step(action)
        _, sim_reward, sim_terminated, _, _ = sim.step(action[None], autoreset=False)
        stock, ours = _stock_state(env), _sim_state(sim)
        assert np.abs(stock["position"] - ours["position"]).max() <= 1e-6
        np.testing.assert_array_equal(stock["target_lane"], ours["target_lane"])
        assert [v.crashed for v in env.unwrapped.road.vehicles] == list(sim.k[0, : sim.count[0], CRASHED] == 1)
        assert abs(reward - sim_reward[0]) < 1e-9 and terminated == sim_terminated[0]
        changing += int((stock["lane"] != stock["target_lane"]).sum())
        if terminated or truncated:
            break
    assert changing > 0  # the stretch had lane changes in it, so MOBIL's and the controller's paths ran


@pytest.mark.slow
def test_trajectories_equal_stock_highway_env_in_full():
    """Issue 10's fidelity check: 200 whole episodes across the scenarios, within 1e-6 m, the same events."""
    runs = [
        compare_batched("highway-fast", 120, 150, "idm"),
        compare_batched("highway-fast", 50, 150, "random", first_seed=1000),
        compare_batched("highway", 20, 200, "idm", reference_fast_path=True),
        compare_batched("highway", 10, 200, "random", first_seed=1000, reference_fast_path=True),
        compare_batched("highway-fast", 30, 40, "random", META, first_seed=2000),
    ]
    assert sum(r["episodes"] for r in runs) >= 230
    for r in runs:
        assert r["first_event_difference_at_step"] is None, r
        assert r["max_position_diff_m"] <= 1e-6, r


def test_episode_runner_gives_the_rows_of_stock_evaluation():
    class Steady:
        def act(self, obs):
            obs = np.asarray(obs)
            action = np.array([0.4, 0.02], dtype=np.float32)
            return action if obs.ndim == 2 else np.tile(action, (len(obs), 1))

    seeds = [21, 22, 23, 24, 25]
    ours = run_episodes("highway-fast", lambda obs, which: Steady().act(obs), seeds, batch=2)
    env = make_env("highway-fast")
    for row, seed in zip(ours, seeds, strict=True):
        stock = run_episode(env, Steady(), seed)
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


def test_sb3_learner_trains_on_the_vec_env():
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import VecEnv

    vec = sb3_vec_env("highway-fast", 4)
    assert isinstance(vec, VecEnv) and vec.num_envs == 4
    vec.seed(3)
    first = vec.reset()
    vec.seed(3)
    np.testing.assert_array_equal(vec.reset(), first)
    model = SAC("MlpPolicy", vec, learning_starts=20, batch_size=16, seed=0, device="cpu")
    model.learn(80)
    assert model.num_timesteps >= 80 and model.replay_buffer.size() > 0
    vec.step_async(np.zeros((4, 2), dtype=np.float32))
    obs, rewards, dones, infos = vec.step_wait()
    assert obs.shape == (4, 7, 9) and rewards.dtype == np.float32 and len(infos) == 4
    assert all(set(info) >= {"rewards", "forward_speed"} for info in infos)


@pytest.mark.parametrize(
    "name,overrides,words",
    [
        ("merge", None, ["straight highways", "corridor", "merge-continuous-v0"]),
        ("corridor", {"show_trajectories": True}, ["recorded trajectories"]),
        (
            "corridor",
            {"other_vehicles_type": "highway_env.vehicle.behavior.IDMVehicle"},
            ["IDMVehicle", "CorridorVehicle"],
        ),
        ("merge", None, ["batched simulator", "merge"]),
        ("highway-fast", {"other_vehicles_type": "highway_env.vehicle.behavior.LinearVehicle"}, ["LinearVehicle"]),
        ("highway-fast", {"action": {"type": "MultiAgentAction"}}, ["MultiAgentAction"]),
        ("highway-fast", {"action": {"type": "DiscreteMetaAction", "target_speeds": [25]}}, ["two target speeds"]),
        ("highway-fast", {"observation": {"type": "OccupancyGrid"}}, ["OccupancyGrid"]),
        ("highway-fast", {"observation": {"order": "shuffled"}}, ["order", "shuffled"]),
    ],
)
def test_unmodelled_scenarios_are_refused_by_name(name, overrides, words):
    with pytest.raises(NavtacticError) as err:
        BatchedHighway(name, 2, overrides)
    message = str(err.value)
    assert all(w in message for w in words) and message.count(". ") == 0


def test_vector_env_spaces_are_gymnasiums():
    v = HighwayVectorEnv("highway-fast", 3, {"action": {"type": "DiscreteAction", "actions_per_axis": 3}})
    assert isinstance(v.single_action_space, gym.spaces.Discrete) and v.single_action_space.n == 9
    obs, _ = v.reset(seed=0)
    obs, reward, terminated, truncated, _ = v.step(np.array([0, 4, 8]))
    assert obs.shape == (3, 7, 9) and reward.shape == (3,) and terminated.dtype == bool


def test_neighbour_ties_are_resolved_as_highway_env_resolves_them():
    """Two vehicles side by side at the same x ahead of a third: highway-env's search takes the last of
    equals as the leader (``s_v <= s_front``); their speeds differ, so the follower's IDM shows which."""
    env = make_env("highway-fast")
    env.reset(seed=4)
    vehicles = env.unwrapped.road.vehicles
    ego = env.unwrapped.vehicle
    ego.position = np.array([0.0, 0.0])  # out of the way, in lane 0
    ego.on_state_update()
    others = [v for v in vehicles if v is not ego]
    follower, first, second = others[0], others[1], others[2]
    for v, x, speed in ((follower, 350.0, 25.0), (first, 430.0, 18.0), (second, 430.0, 28.0)):
        v.position = np.array([x, 4.0 + (0.5 if v is second else 0.0)])  # both leaders on lane 1
        v.speed, v.heading = speed, 0.0
        v.on_state_update()
        v.target_lane_index = v.lane_index
    for i, v in enumerate(others[3:]):
        v.position = np.array([1000.0 + 60 * i, 8.0])
        v.on_state_update()
        v.target_lane_index = v.lane_index
    sim = BatchedHighway("highway-fast", 1)
    sim.reset([0])
    sim.copy_from_env(0, env)
    env.step(np.zeros(2, dtype=np.float32))
    sim.step(np.zeros((1, 2), dtype=np.float32), autoreset=False)
    stock, ours = _stock_state(env), _sim_state(sim)
    assert np.abs(stock["speed"] - ours["speed"]).max() <= 1e-9
    assert np.abs(stock["position"] - ours["position"]).max() <= 1e-9


def test_traffic_gives_way_to_a_meta_action_ego_heading_for_the_same_lane():
    """IDMVehicle aborts its lane change when a ControlledVehicle (the meta-action ego is one) heads for the
    same lane just ahead of it; the plain continuous ego does not count."""
    overrides = {**META, "policy_frequency": 5, "vehicles_count": 4}
    env = make_env("highway-fast", overrides)
    env.reset(seed=1)
    road, ego = env.unwrapped.road, env.unwrapped.vehicle
    others = [v for v in road.vehicles if v is not ego]

    def place(v, x: float, lane: int, target: int) -> None:
        v.position, v.heading, v.speed = np.array([x, 4.0 * lane]), 0.0, 25.0
        v.lane_index = road.network.get_closest_lane_index(v.position, v.heading)
        v.lane = road.network.get_lane(v.lane_index)
        v.target_lane_index = (*v.lane_index[:2], target)

    place(ego, 300.0, 0, 1)
    place(others[0], 295.0, 2, 1)  # 5 m behind the ego, both heading for the middle lane
    for j, v in enumerate(others[1:]):
        place(v, 600.0 + 60 * j, j % 3, j % 3)
    sim = BatchedHighway("highway-fast", 1, overrides)
    sim.reset([0])
    sim.copy_from_env(0, env)
    env.step(1)
    sim.step(np.array([1]), autoreset=False)
    i = road.vehicles.index(others[0])
    assert others[0].target_lane_index[2] == sim.k[0, i, TARGET_LANE] == 2  # it gave way
