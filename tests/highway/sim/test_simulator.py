"""The batched simulator against stock highway-env on the highways: initial states, whole trajectories
under continuous, quantized and meta-actions, states copied out of highway-env, what it refuses.

The default tests compare with stock highway-env's side recorded in tests/data/highway (tests/highway/golden.py);
the ``_live`` ones (``pytest -m slow``) run highway-env beside it."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from navtactic.errors import NavtacticError
from navtactic.highway.bench import compare_batched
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
from tests.highway import golden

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


_stock_state = golden.highway_state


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


def _check_resets(name: str, overrides: dict | None, seeds: list[int], states: list[dict], after: dict) -> None:
    """Reset with ``seeds``: stock highway-env's ``states``; the next reset of the last environment: ``after``."""
    sim = BatchedHighway(name, 3, overrides)
    sim.reset(seeds)
    for b, stock in enumerate(states):
        ours = _sim_state(sim, b)
        assert ours["ego"] == stock["ego"]
        for key in ("position", "speed", "heading", "lane", "target_lane", "target_speed", "timer", "delta"):
            np.testing.assert_array_equal(ours[key], stock[key], err_msg=key)
    # the next episode of each environment follows the stock environment's next reset
    sim.reset_envs([2], [None])
    for key in ("position", "speed", "timer", "delta"):
        np.testing.assert_array_equal(_sim_state(sim, 2)[key], after[key], err_msg=key)


RESETS = ["resets-highway-fast", "resets-highway", "resets-meta"]


@pytest.mark.parametrize("record", RESETS)
def test_reset_draws_highway_envs_initial_state_exactly(record):
    r, stock = golden.RECORDS[record], golden.load(record)
    _check_resets(r.scenario, stock["overrides"], r.args["seeds"], stock["states"], stock["next"])


@pytest.mark.slow
@pytest.mark.parametrize("record", RESETS)
def test_reset_draws_highway_envs_initial_state_exactly_live(record):
    r, stock = golden.RECORDS[record], golden.record(record)
    _check_resets(r.scenario, r.overrides, r.args["seeds"], stock["states"], stock["next"])


def _check_distribution(stock: list[dict]) -> None:
    """Over many resets with other seeds: the same vehicle counts, gaps and speeds as stock highway-env."""
    sim = BatchedHighway("highway-fast", 120)
    sim.reset(5_000)
    ours = [_sim_state(sim, b) for b in range(sim.num_envs)]
    for s in ours:
        s["x"] = s["position"][:, 0]

    def gaps(states):
        out = []
        for s in states:
            x = np.sort(s["x"])
            out += list(np.diff(x))
        return out

    for pick in (lambda s: list(s["speed"]), lambda s: [s["x"][s["ego"]]]):
        a = [v for s in ours for v in pick(s)]
        b = [v for s in stock for v in pick(s)]
        assert _ks_pvalue(a, b) > 1e-3
    assert _ks_pvalue(gaps(ours), gaps(stock)) > 1e-3
    lanes = [
        np.bincount(np.concatenate([s["lane"] for s in states]), minlength=3) / (21 * 120) for states in (ours, stock)
    ]
    assert np.abs(lanes[0] - lanes[1]).max() < 0.05
    assert {len(s["speed"]) for s in ours} == {len(s["speed"]) for s in stock} == {21}


def test_initial_states_follow_highway_envs_distribution():
    _check_distribution(golden.load("distribution-highway-fast")["states"])


@pytest.mark.slow
def test_initial_states_follow_highway_envs_distribution_live():
    _check_distribution(golden.record("distribution-highway-fast")["states"])


def _assert_equal_trajectories(r: dict, episodes: int) -> None:
    assert r["steps"] >= episodes * 5
    assert r["first_event_difference_at_step"] is None
    assert r["max_position_diff_m"] <= 1e-6 and r["max_observation_diff"] <= 1e-5


@pytest.mark.parametrize(
    "record",
    [
        "trajectory-highway-fast-idm",
        "trajectory-highway-fast-random",
        "trajectory-highway-idm",
        "trajectory-highway-random",
    ],
)
def test_trajectories_equal_stock_highway_env(record):
    _assert_equal_trajectories(golden.compare_trajectory(record), golden.RECORDS[record].args["episodes"])


@pytest.mark.slow
@pytest.mark.parametrize(
    "name,actions,episodes,steps",
    [
        ("highway-fast", "idm", 1, 150),
        ("highway-fast", "idm", 3, 150),  # 50 s: IDM+MOBIL drives stock slowly
        ("highway-fast", "random", 6, 150),
        ("highway", "idm", 1, 60),
        ("highway", "random", 2, 60),
    ],
)
def test_trajectories_equal_stock_highway_env_live(name, actions, episodes, steps):
    _assert_equal_trajectories(compare_batched(name, episodes, steps, actions), episodes)


META = golden.META


@pytest.mark.parametrize(
    "record",
    ["trajectory-meta-1hz", "trajectory-meta-5hz", "trajectory-meta-highway", "trajectory-meta-longitudinal"],
)
def test_meta_actions_equal_stock_highway_env(record):
    _assert_equal_trajectories(golden.compare_trajectory(record), golden.RECORDS[record].args["episodes"])


@pytest.mark.slow
@pytest.mark.parametrize(
    "name,overrides,episodes",
    [
        ("highway-fast", META, 8),
        ("highway-fast", {**META, "policy_frequency": 5}, 4),
        ("highway", {"action": {"type": "DiscreteMetaAction", "target_speeds": [15, 20, 25, 30]}}, 2),
        ("highway-fast", {"action": {"type": "DiscreteMetaAction", "lateral": False}}, 2),
    ],
)
def test_meta_actions_equal_stock_highway_env_live(name, overrides, episodes):
    _assert_equal_trajectories(compare_batched(name, episodes, 40, "random", overrides, first_seed=10), episodes)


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
    r = golden.compare_trajectory("trajectory-quantized")
    assert r["first_event_difference_at_step"] is None and r["max_position_diff_m"] <= 1e-6


@pytest.mark.slow
def test_quantized_actions_equal_stock_highway_env_live():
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


@pytest.mark.parametrize(
    "name,overrides,words",
    [
        ("merge", None, ["straight highways", "corridor", "merge-continuous-v0"]),
        ("corridor", {**golden.DROP, "show_trajectories": True}, ["recorded trajectories"]),
        (
            "corridor",
            {**golden.DROP, "other_vehicles_type": "highway_env.vehicle.behavior.IDMVehicle"},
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


def test_driving_against_the_lane_loses_progress_as_in_highway_env():
    """The ego facing backwards at 20 m/s: the forward speed is negative and the progress term a loss,
    in the batched simulator as in highway-env (tests/highway/test_reward.py's stock case)."""
    overrides = {"vehicles_count": 1, "lanes_count": 5, "initial_lane_id": 2}
    env = make_env("highway-fast", overrides)
    env.reset(seed=2)
    ego = env.unwrapped.vehicle
    ego.heading, ego.speed = np.pi, 20.0
    sim = BatchedHighway("highway-fast", 1, overrides)
    sim.reset([2])
    sim.copy_from_env(0, env)
    _, reward, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    _, sim_reward, _, _, sim_info = sim.step(np.zeros((1, 2), dtype=np.float32), autoreset=False)
    assert info["forward_speed"] < -19 and info["rewards"]["progress"] < 0 and reward < 0
    assert sim_info["forward_speed"][0] == pytest.approx(info["forward_speed"], abs=1e-9)
    assert sim_info["rewards"][0, 0] == pytest.approx(info["rewards"]["progress"], abs=1e-12)
    assert sim_reward[0] == pytest.approx(reward, abs=1e-12)
