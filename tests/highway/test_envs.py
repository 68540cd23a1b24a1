"""navtactic's highway-env environments: merge-v0 for continuous actions, obstacles observed without NaN,
and part of the traffic behind the ego (stock highway-env's road without it)."""

from __future__ import annotations

import numpy as np
import pytest

from navtactic.highway.drivers import LaneDriver
from navtactic.highway.scenarios import FEATURES_RANGE, SCENARIOS, make_env

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.mark.parametrize(
    "name, overrides",
    [("merge", {}), ("corridor", {"route": {"net": "corridor-drop", "from": "ab", "to": "cd"}, "vehicles_count": 0})],
)
def test_obstacles_in_view_are_observed_without_nan(name, overrides):
    env = make_env(name, overrides)
    obs, _ = env.reset(seed=0)
    lane, seen = LaneDriver(), 0
    lane.reset(env)
    done = False
    while not done:
        assert np.isfinite(obs).all()
        standing = np.abs(obs[1:, 3] * FEATURES_RANGE["vx"][1] + env.unwrapped.vehicle.speed) < 1e-6
        seen += int((standing & (obs[1:, 0] > 0)).any())  # a standing object in view
        obs, _, terminated, truncated, _ = env.step(lane.act(obs))
        done = terminated or truncated
    assert seen > 0


def test_stock_merge_v0_cannot_take_continuous_actions():
    """Why the merge scenario has its own class: merge-v0 itself raises at reset."""
    import gymnasium as gym
    import highway_env  # noqa: F401

    with pytest.raises(ValueError, match="truth value"):
        gym.make("merge-v0", config={"action": {"type": "ContinuousAction"}})


@pytest.mark.parametrize("name, behind", [("highway-fast", 5), ("highway", 12)])
def test_part_of_the_traffic_starts_behind_the_ego(name, behind):
    """highway-env spawns every vehicle ahead of the ego (its issue #312); ours puts some behind."""
    env = make_env(name)
    for seed in (0, 1):
        env.reset(seed=seed)
        road, ego = env.unwrapped.road, env.unwrapped.vehicle
        gaps = [v.position[0] - ego.position[0] for v in road.vehicles if v is not ego]
        assert len(gaps) == env.unwrapped.config["vehicles_count"]
        assert sum(gap < 0 for gap in gaps) == behind
    env.close()


def test_without_traffic_behind_the_road_is_stock_highway_env():
    import gymnasium as gym

    config = SCENARIOS["highway-fast"].env_config({"vehicles_behind": 0})
    ours = make_env("highway-fast", {"vehicles_behind": 0}).unwrapped
    stock = gym.make("highway-fast-v0", config={k: v for k, v in config.items() if k != "vehicles_behind"}).unwrapped
    for env in (ours, stock):
        env.reset(seed=4)
    positions = [np.array([v.position for v in env.road.vehicles]) for env in (ours, stock)]
    assert np.array_equal(*positions)
    assert [v.check_collisions for v in ours.road.vehicles] == [v.check_collisions for v in stock.road.vehicles]


def test_traffic_that_runs_into_the_end_of_merges_ramp_crashes_there():
    """merge-v0's ramp ends at an obstacle (here a LaneObstacle, observed without NaN): still an obstacle
    that a car on the ramp too close to stop runs into."""
    env = make_env("merge")
    env.reset(seed=0)
    u = env.unwrapped
    (end,) = u.road.objects
    car = u.road.vehicles[-1]  # the car that merges from the ramp
    lane = u.road.network.get_lane(end.lane_index)
    s, _ = lane.local_coordinates(end.position)
    car.position, car.heading, car.speed = lane.position(s - 9.0, 0), lane.heading_at(s - 9.0), 18.0
    car.on_state_update()
    car.target_lane_index = car.lane_index
    for _ in range(4):
        env.step(np.zeros(2, dtype=np.float32))
    assert car.crashed and end.crashed and car.position[0] < end.position[0]
