"""The batched simulator on the corridor against stock highway-env: initial states, trajectories through
lane drops and merges, the route's end and a missed lane, traffic that runs into a lane's end.

The default tests compare with stock highway-env's side recorded in tests/data/highway (tests/highway/golden.py);
the ``_live`` ones (``pytest -m slow``) run highway-env beside it."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from navtactic.highway.bench import compare_batched
from navtactic.highway.scenarios import make_env
from navtactic.highway.sim.layout import (
    DELTA,
    HEADING,
    LANE,
    MISSED,
    SPEED,
    TARGET_LANE,
    TARGET_SPEED,
    TIMER,
    VMIN,
    X,
    Y,
)
from navtactic.highway.sim.simulator import BatchedHighway
from tests.highway import golden

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning", "ignore::UserWarning")
warnings.filterwarnings("ignore", category=DeprecationWarning)

DROP = golden.DROP


_stock = golden.corridor_state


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


def _check_resets(overrides: dict | None, seeds: list[int], states: list[dict], after: dict) -> None:
    """CorridorEnv._make_vehicles draw for draw: speeds, gaps, lanes, IDM exponents; the lane ends as objects."""
    sim = BatchedHighway("corridor", 3, overrides)
    sim.reset(seeds)
    for b, stock in enumerate(states):
        _assert_same(_ours(sim, b), stock)
        assert sim.ego[b] == 0 and len(sim.objects) == len(stock["objects"]) >= 1
        assert (sim.k[b, sim.count[b] - len(sim.objects) : sim.count[b], LANE] >= 0).all()
    sim.reset_envs([2], [None])  # the next episode follows the stock environment's next reset
    _assert_same(_ours(sim, 2), after)


@pytest.mark.parametrize("record", ["resets-corridor-a10", "resets-corridor-drop"])
def test_reset_draws_the_corridors_initial_state_exactly(record):
    r, stock = golden.RECORDS[record], golden.load(record)
    _check_resets(stock["overrides"], r.args["seeds"], stock["states"], stock["next"])


@pytest.mark.slow
@pytest.mark.parametrize("record", ["resets-corridor-a10", "resets-corridor-drop"])
def test_reset_draws_the_corridors_initial_state_exactly_live(record):
    r, stock = golden.RECORDS[record], golden.record(record)
    _check_resets(r.overrides, r.args["seeds"], stock["states"], stock["next"])


@pytest.mark.slow
def test_lane_drops_and_merges_equal_stock_highway_env():
    """The IDM driver through the drop network: traffic merges out of the lane that ends (MOBIL's
    safety rule, the merge timer, creeping), and the ego reaches the route's end, as in highway-env.
    (A minute: the default run has the drop's merges over 110 steps in the parametrised test below.)"""
    r = compare_batched("corridor", 1, 300, "idm", DROP, first_seed=1)
    assert r["first_event_difference_at_step"] is None, r
    assert r["max_position_diff_m"] <= 1e-6 and r["max_observation_diff"] <= 1e-5, r
    assert r["merging"] > 50 and r["route_completed"] == 1, r


def _assert_equal_trajectories(r: dict, actions: str, episodes: int) -> None:
    assert r["first_event_difference_at_step"] is None, r
    assert r["max_position_diff_m"] <= 1e-6 and r["max_observation_diff"] <= 1e-5, r
    if actions == "lane":
        assert r["crashed"] == episodes  # into the obstacle at the lane's end, in every episode


@pytest.mark.parametrize(
    "record",
    [
        "trajectory-corridor-lane-end",  # the lane keeper runs into the lane's end
        "trajectory-corridor-drop-random",
        "trajectory-corridor-a10-random",
        "trajectory-corridor-drop-idm",  # a car stands at the lane's end at a slightly negative speed: numpy's tan & co
        "trajectory-corridor-a10-idm",  # the A10 route: 3 then 4 lanes (the 4th forbidden: it ends), neighbours across
        "trajectory-corridor-drt-idm",  # DRT's lane drops: the ego's IDM+MOBIL keeps to its route's lanes
        "trajectory-corridor-drt-lights",  # DRT's traffic lights: the ego waits in a queue at a red light
        "trajectory-corridor-meta",
    ],
)
def test_trajectories_equal_stock_on_the_corridor(record):
    args = golden.RECORDS[record].args
    _assert_equal_trajectories(golden.compare_trajectory(record), args.get("actions", "idm"), args["episodes"])


@pytest.mark.slow
@pytest.mark.parametrize(
    "overrides,actions,episodes,steps,first_seed",
    [
        ({**DROP, "initial_lane_id": 0}, "lane", 1, 150, 0),  # the lane keeper runs into the lane's end
        ({**DROP, "initial_lane_id": 0}, "lane", 3, 150, 0),  # two more episodes
        (DROP, "random", 4, 60, 0),
        (None, "random", 3, 60, 0),
        (DROP, "idm", 1, 110, 5),  # a car stands at the lane's end at a slightly negative speed: numpy's own tan & co
        (None, "idm", 1, 170, 0),  # the A10 route: 3 then 4 lanes (the 4th forbidden: it ends), neighbours across
        ({**DROP, "action": {"type": "DiscreteMetaAction"}}, "random", 3, 60, 10),
    ],
)
def test_trajectories_equal_stock_on_the_corridor_live(overrides, actions, episodes, steps, first_seed):
    r = compare_batched("corridor", episodes, steps, actions, overrides, first_seed=first_seed)
    _assert_equal_trajectories(r, actions, episodes)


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


def test_every_car_is_checked_against_the_lane_ends_as_in_highway_env():
    """Not only the ego or the first car: the last two cars of the road, driven into the lane's end one
    behind the other (traffic does not collide with itself), both crash there as in highway-env."""
    overrides = {**DROP, "vehicles_count": 3, "vehicles_behind": 0}
    env = make_env("corridor", overrides)
    env.reset(seed=2)
    u = env.unwrapped
    end = u.road.objects[0].position[0]  # bc's left lane ends there
    first, *last = u.road.vehicles[1:]
    placed = [(first, end + 100.0, 4.0, 20.0), (last[0], end - 9.0, 0.3, 18.0), (last[1], end - 14.0, -0.2, 18.0)]
    for car, x, y, speed in placed:
        car.position, car.speed, car.heading = np.array([x, y]), speed, 0.0
        car.on_state_update()
        car.target_lane_index = car.lane_index
    sim = BatchedHighway("corridor", 1, overrides)
    sim.reset([2])
    sim.copy_from_env(0, env)
    for _ in range(10):
        action = np.zeros(2, dtype=np.float32)
        env.step(action)
        sim.step(action[None], autoreset=False)
        stock, ours = _stock(env), _ours(sim, 0)
        assert np.abs(stock["position"] - ours["position"]).max() <= 1e-9
        assert [v.crashed for v in u.road.vehicles] == list(sim.k[0, : len(u.road.vehicles), 3] == 1)
    assert last[0].crashed and last[1].crashed and not first.crashed and not u.vehicle.crashed


def test_arriving_at_the_end_of_the_route_is_not_leaving_the_road_as_in_highway_env():
    """The step that completes the route carries the car past the last lane's end: no off-road penalty,
    in the batched simulator as in highway-env (tests/highway/test_corridor.py's stock case)."""
    overrides = {"route": {"net": "corridor-drop", "from": "ab", "to": "bc"}, "vehicles_count": 0}
    env = make_env("corridor", overrides)
    env.reset(seed=0)
    ego = env.unwrapped.vehicle
    ego.position = np.array([env.unwrapped.length - 1.0, ego.position[1]])
    ego.speed = 35.0  # 7 m in the step: 6 m past the end, beyond the lane's slack of one car length
    sim = BatchedHighway("corridor", 1, overrides)
    sim.reset([0])
    sim.copy_from_env(0, env)
    _, reward, terminated, _, info = env.step(np.zeros(2, dtype=np.float32))
    _, sim_reward, sim_terminated, _, sim_info = sim.step(np.zeros((1, 2), dtype=np.float32), autoreset=False)
    assert info["route_completed"] and terminated and not info["offroad"] and reward > 0
    assert sim_info["route_completed"][0] and sim_terminated[0] and not sim_info["offroad"][0]
    assert sim_reward[0] == pytest.approx(reward, abs=1e-9) and sim_info["rewards"][0, 2] == 0.0
