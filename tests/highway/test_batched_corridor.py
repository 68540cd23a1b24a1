"""The batched simulator on the corridor against stock highway-env: initial states, trajectories through
lane drops and merges, the route's end and a missed lane, and the evaluation's figures."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from navtactic.highway.bench import compare_batched
from navtactic.highway.evaluation import evaluate
from navtactic.highway.scenarios import make_env
from navtactic.highway.sim.layout import (
    COMPLETED,
    DELTA,
    HEADING,
    LANE,
    MISSED,
    OBSTACLE,
    SPEED,
    TARGET_LANE,
    TARGET_SPEED,
    TIMER,
    VMIN,
    X,
    Y,
)
from navtactic.highway.sim.simulator import BatchedHighway
from navtactic.highway.sim.vector import HighwaySimEnv, HighwayVectorEnv

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning", "ignore::UserWarning")
warnings.filterwarnings("ignore", category=DeprecationWarning)

DROP = {"route": {"net": "corridor-drop", "from": "ab", "to": "cd"}}
"""tests/highway/test_corridor.py's network: 3 lanes, then 3 of which the left one ends, then 2."""


def _stock(env) -> dict:
    vehicles = env.unwrapped.road.vehicles
    return {
        "position": np.array([v.position for v in vehicles]),
        "speed": np.array([v.speed for v in vehicles]),
        "heading": np.array([v.heading for v in vehicles]),
        "lane": [v.lane_index for v in vehicles],
        "target_lane": [getattr(v, "target_lane_index", v.lane_index) for v in vehicles],
        "target_speed": np.array([getattr(v, "target_speed", 0.0) for v in vehicles]),
        "timer": np.array([getattr(v, "timer", 0.0) for v in vehicles]),
        "delta": np.array([v.DELTA if hasattr(v, "timer") else 0.0 for v in vehicles]),
        "min_speed": np.array([v.MIN_SPEED for v in vehicles[1:]]),  # the ego's: the action's, set at each act
        "objects": np.array([o.position for o in env.unwrapped.road.objects]).reshape(-1, 2),
    }


def _ours(sim: BatchedHighway, b: int) -> dict:
    n = sim.count[b] - len(sim.objects)
    f, k = sim.f[b], sim.k[b]
    return {
        "position": f[:n][:, [X, Y]],
        "speed": f[:n, SPEED],
        "heading": f[:n, HEADING],
        "lane": [sim.lane_keys[q] for q in k[:n, LANE]],
        "target_lane": [sim.lane_keys[q] for q in k[:n, TARGET_LANE]],
        "target_speed": f[:n, TARGET_SPEED],
        "timer": f[:n, TIMER],
        "delta": f[:n, DELTA],
        "min_speed": f[1:n, VMIN],
        "objects": f[n : sim.count[b]][:, [X, Y]],
    }


def _assert_same(ours: dict, stock: dict) -> None:
    assert len(ours["speed"]) == len(stock["speed"])
    for key, value in stock.items():
        if isinstance(value, list):
            assert ours[key] == value, key
        else:
            np.testing.assert_array_equal(ours[key], value, err_msg=key)


@pytest.mark.parametrize("overrides", [None, DROP])
def test_reset_draws_the_corridors_initial_state_exactly(overrides):
    """CorridorEnv._make_vehicles draw for draw: speeds, gaps, lanes, IDM exponents; the lane ends as objects."""
    env = make_env("corridor", overrides)
    sim = BatchedHighway("corridor", 3, overrides)
    sim.reset([5, 6, 7])
    for b, seed in enumerate([5, 6, 7]):
        env.reset(seed=seed)
        _assert_same(_ours(sim, b), _stock(env))
        assert sim.ego[b] == 0 and len(sim.objects) == len(env.unwrapped.road.objects) >= 1
        assert (sim.k[b, sim.count[b] - len(sim.objects) : sim.count[b], LANE] >= 0).all()
    sim.reset_envs([2], [None])  # the next episode follows the stock environment's next reset
    env.reset()
    _assert_same(_ours(sim, 2), _stock(env))


@pytest.mark.slow
def test_lane_drops_and_merges_equal_stock_highway_env():
    """The IDM driver through the drop network: traffic merges out of the lane that ends (MOBIL's
    safety rule, the merge timer, creeping), and the ego reaches the route's end, as in highway-env.
    (A minute: the default run has the drop's merges over 110 steps in the parametrised test below.)"""
    r = compare_batched("corridor", 1, 300, "idm", DROP, first_seed=1)
    assert r["first_event_difference_at_step"] is None, r
    assert r["max_position_diff_m"] <= 1e-6 and r["max_observation_diff"] <= 1e-5, r
    assert r["merging"] > 50 and r["route_completed"] == 1, r


@pytest.mark.parametrize(
    "overrides,actions,episodes,steps,first_seed",
    [
        ({**DROP, "initial_lane_id": 0}, "lane", 1, 150, 0),  # the lane keeper runs into the lane's end
        pytest.param({**DROP, "initial_lane_id": 0}, "lane", 3, 150, 0, marks=pytest.mark.slow),  # two more episodes
        (DROP, "random", 4, 60, 0),
        (None, "random", 3, 60, 0),
        (DROP, "idm", 1, 110, 5),  # a car stands at the lane's end at a slightly negative speed: numpy's own tan & co
        (
            None,
            "idm",
            1,
            170,
            0,
        ),  # the A10 route: 3 then 4 lanes (the 4th forbidden: it ends), neighbours across segments
        ({**DROP, "action": {"type": "DiscreteMetaAction"}}, "random", 3, 60, 10),
    ],
)
def test_trajectories_equal_stock_on_the_corridor(overrides, actions, episodes, steps, first_seed):
    r = compare_batched("corridor", episodes, steps, actions, overrides, first_seed=first_seed)
    assert r["first_event_difference_at_step"] is None, r
    assert r["max_position_diff_m"] <= 1e-6 and r["max_observation_diff"] <= 1e-5, r
    if actions == "lane":
        assert r["crashed"] == episodes  # into the obstacle at the lane's end, in every episode


def test_obstacles_are_observed_as_highway_env_observes_them():
    """A lane end ahead of the ego is a row of the Kinematics observation (its heading, which
    RoadObject.to_dict lacks, is NaN as in highway-env)."""
    overrides = {
        **DROP,
        "initial_lane_id": 0,
        "vehicles_count": 0,
        "observation": {"features": ["presence", "x", "y", "vx", "heading", "lat_off", "long_off"]},
    }
    env = make_env("corridor", overrides)
    obs, _ = env.reset(seed=3)
    u = env.unwrapped
    u.vehicle.position = np.array([600.0, 0.0])
    u.vehicle.on_state_update()
    sim = BatchedHighway("corridor", 1, overrides)
    sim.reset([3])
    sim.copy_from_env(0, env)
    action = np.zeros(2, dtype=np.float32)
    obs, *_ = env.step(action)
    ours, *_ = sim.step(action[None], autoreset=False)
    assert obs[1, 0] == 1 and np.isnan(obs[1, 4])
    np.testing.assert_array_equal(np.isnan(ours[0]), np.isnan(obs))
    np.testing.assert_allclose(np.nan_to_num(ours[0]), np.nan_to_num(obs), atol=1e-6)


def test_a_missed_lane_ends_the_episode_as_in_highway_env():
    """The ego last seen in the lane that ends (bc's left lane), now past its obstacle in the next
    segment: it missed its lane (CorridorEnv.step's bookkeeping), and is off the road."""
    overrides = {**DROP, "initial_lane_id": 0, "vehicles_count": 0}
    env = make_env("corridor", overrides)
    env.reset(seed=1)
    u = env.unwrapped
    u.vehicle.position, u.vehicle.speed = np.array([694.0, 0.0]), 20.0
    u.vehicle.on_state_update()
    u.segment_index, u._last_lane = 1, 0
    sim = BatchedHighway("corridor", 1, overrides)
    sim.reset([1])
    sim.copy_from_env(0, env)
    for _ in range(10):
        action = np.zeros(2, dtype=np.float32)
        _, reward, terminated, truncated, info = env.step(action)
        _, sim_reward, sim_terminated, _, sim_info = sim.step(action[None], autoreset=False)
        assert abs(reward - sim_reward[0]) < 1e-9 and terminated == sim_terminated[0]
        for key in ("route_completed", "missed_lane", "offroad"):
            assert info[key] == sim_info[key][0], key
        assert info["route_progress"] == pytest.approx(sim_info["route_progress"][0], abs=1e-12)
        if terminated or truncated:
            break
    assert info["missed_lane"] and sim.route[0, MISSED] == 1 and not info["route_completed"]


def test_stock_and_batched_evaluations_of_a_policy_give_the_same_figures():
    class Steady:
        def act(self, obs):
            obs = np.asarray(obs)
            action = np.array([0.0, 0.0], dtype=np.float32)
            return action if obs.ndim == 2 else np.tile(action, (len(obs), 1))

    rows, summary = evaluate("corridor", Steady(), 6, seed=3, overrides=DROP, simulator="stock")
    ours, our_summary = evaluate("corridor", Steady(), 6, seed=3, overrides=DROP, simulator="batched")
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
    assert set(summary) == set(our_summary) and "route_completion_rate" in summary
    for key, value in summary.items():
        assert our_summary[key] == pytest.approx(value, abs=1e-9), key
    assert {r.route_completed for r in rows} == {True, False} and any(r.collision for r in rows)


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


@pytest.mark.slow
def test_corridor_trajectories_equal_stock_in_full():
    runs = [
        compare_batched("corridor", 8, 300, "idm", DROP),
        compare_batched("corridor", 4, 600, "idm", None, first_seed=100),
        compare_batched("corridor", 20, 100, "random", DROP, first_seed=1000),
        compare_batched("corridor", 20, 100, "random", None, first_seed=2000),
        compare_batched("corridor", 10, 150, "lane", {**DROP, "initial_lane_id": 0}, first_seed=3000),
        compare_batched(
            "corridor", 10, 60, "random", {**DROP, "action": {"type": "DiscreteMetaAction"}}, first_seed=4000
        ),
    ]
    for r in runs:
        assert r["first_event_difference_at_step"] is None, r
        assert r["max_position_diff_m"] <= 1e-6, r
    assert sum(r["route_completed"] for r in runs) >= 8 and sum(r["merging"] for r in runs) > 500


def test_traffic_that_runs_into_a_lane_end_is_pushed_off_it_as_in_highway_env():
    """A car too close to its lane's obstacle to stop hits it: highway-env gives the car the whole impact
    (the obstacle does not move) and both are crashed."""
    overrides = {**DROP, "vehicles_count": 3, "vehicles_behind": 0}
    env = make_env("corridor", overrides)
    env.reset(seed=2)
    u = env.unwrapped
    car = u.road.vehicles[1]
    end = u.road.objects[0].position[0]  # bc's left lane ends there
    car.position, car.speed, car.heading = np.array([end - 9.0, 0.3]), 18.0, 0.0
    car.on_state_update()
    car.target_lane_index = car.lane_index
    sim = BatchedHighway("corridor", 1, overrides)
    sim.reset([2])
    sim.copy_from_env(0, env)
    crashed = False
    for _ in range(8):
        action = np.zeros(2, dtype=np.float32)
        env.step(action)
        sim.step(action[None], autoreset=False)
        stock, ours = _stock(env), _ours(sim, 0)
        assert np.abs(stock["position"] - ours["position"]).max() <= 1e-9
        assert car.crashed == bool(sim.k[0, 1, 3])
        crashed |= car.crashed
    assert crashed
