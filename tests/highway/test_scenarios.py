"""The highway scenarios: continuous actions everywhere (merge-v0 included), no reversing, fixed
observation ranges, the tactical reward's terms and time limit, and the reward audit against IDM."""

from __future__ import annotations

import numpy as np
import pytest

from navtactic.errors import NavtacticError
from navtactic.highway.drivers import HACKS, IDMDriver, LaneDriver, driver
from navtactic.highway.evaluation import episode_seeds, evaluate
from navtactic.highway.reward import COLLISION, OFFROAD
from navtactic.highway.scenarios import FEATURES, FEATURES_RANGE, SCENARIOS, make_env

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_every_scenario_takes_continuous_actions(name):
    env = make_env(name)
    obs, info = env.reset(seed=3)
    assert env.action_space.shape == (2,) and obs.shape == (7, len(FEATURES))
    assert set(info["rewards"]) == {"progress", "collision", "offroad"}
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(np.array([0.2, 0.0], dtype=np.float32))
        assert reward == pytest.approx(sum(info["rewards"].values()))
        if terminated or truncated:
            break
    config = env.unwrapped.config
    assert config["policy_frequency"] == 5 and config["action"]["speed_range"] == [0.0, 40.0]
    env.close()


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


def test_observation_ranges_do_not_follow_the_lane_count():
    ranges = []
    for lanes in (2, 5):
        env = make_env("highway-fast", {"lanes_count": lanes})
        env.reset(seed=0)
        env.step(np.zeros(2, dtype=np.float32))
        ranges.append(env.unwrapped.observation_type.features_range)
        env.close()
    assert ranges[0] == ranges[1] == FEATURES_RANGE


def test_full_brake_stops_at_zero_and_earns_no_progress():
    env = make_env("highway-fast", {"vehicles_count": 1})
    env.reset(seed=1)
    progress, speeds = [], []
    for _ in range(80):
        _, _, terminated, _, info = env.step(np.array([-1.0, 0.0], dtype=np.float32))
        progress.append(info["rewards"]["progress"])
        speeds.append(env.unwrapped.vehicle.speed)
        assert not terminated
    # braking never turns into reversing: highway-env's speed floor (0 here, -40 m/s by default) is a
    # correction after the step, so the speed dips one braking step (1 m/s) below 0 and comes back
    assert min(speeds) >= -1.0 - 1e-9 and abs(speeds[-1]) < 0.01
    assert progress[0] > 0 and abs(sum(progress[-20:])) < 1e-4
    env.close()


def test_progress_is_the_velocity_along_the_lane():
    """Facing backwards at 20 m/s loses progress (highway-env's speed term paid for it); driving
    straight along the lane at the limit earns the full share of the step."""
    env = make_env("highway-fast", {"vehicles_count": 1, "lanes_count": 5, "initial_lane_id": 2})
    env.reset(seed=2)
    ego = env.unwrapped.vehicle
    ego.heading, ego.speed = np.pi, 20.0
    _, reward, terminated, _, info = env.step(np.array([0.0, 0.0], dtype=np.float32))
    assert not terminated and info["forward_speed"] == pytest.approx(-20.0, abs=0.5)
    assert info["rewards"]["progress"] == pytest.approx(-20.0 / 30.0 * 0.2 / 30.0, rel=0.03) and reward < 0
    env.reset(seed=2)
    env.unwrapped.vehicle.heading, env.unwrapped.vehicle.speed = 0.0, 30.0
    _, _, _, _, info = env.step(np.array([0.0, 0.0], dtype=np.float32))
    assert info["rewards"]["progress"] == pytest.approx(0.2 / 30.0, rel=1e-6)
    env.close()


def test_time_limit_is_the_scenarios_duration():
    env = make_env("merge", {"vehicles_count": 0})  # merge-v0 has no time limit of its own
    env.reset(seed=0)
    steps, done = 0, False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.array([-1.0, 0.0], dtype=np.float32))
        steps += 1
        done = terminated or truncated
    assert truncated and not terminated and steps == SCENARIOS["merge"].duration * 5
    env.close()


def test_a_crash_costs_more_than_a_whole_drive_earns():
    """A full episode at the speed limit earns 1.0; a collision or leaving the road costs 2, so an
    episode that ends in a crash returns less than nothing."""
    env = make_env("highway-fast")
    env.reset(seed=0)
    total, info, terminated = 0.0, {}, False
    while not terminated:  # flat out in its lane: it rear-ends someone
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        total += reward
        assert not truncated
    assert info["rewards"]["collision"] == COLLISION and env.unwrapped.vehicle.crashed
    assert 0 < total - COLLISION <= 1.0 and total < 0
    assert OFFROAD == COLLISION < -1.0
    env.close()


def test_reward_hacks_score_clearly_below_idm():
    """Stand still, turn around, spin, weave, leave the road: each earned highway-env's own reward
    with continuous actions; on the same seeds each scores far below IDM+MOBIL here."""
    _, idm = evaluate("highway-fast", IDMDriver(), episodes=2)
    assert idm["collision_rate"] == 0 and idm["offroad_rate"] == 0 and idm["mean_return"] > 0.5
    for name in HACKS:
        _, hack = evaluate("highway-fast", driver(name), episodes=2)
        assert hack["mean_return"] < 0.5 * idm["mean_return"], (name, hack)
    _, lane = evaluate("highway-fast", LaneDriver(), episodes=2)
    assert lane["mean_return"] < idm["mean_return"]


def test_same_seeds_same_evaluation_and_disjoint_from_training_seeds():
    first, summary = evaluate("highway-fast", IDMDriver(), episodes=2, seed=4)
    again, summary_again = evaluate("highway-fast", IDMDriver(), episodes=2, seed=4)
    assert [r.to_dict() for r in first] == [r.to_dict() for r in again] and summary == summary_again
    low, high = summary["mean_speed_ci"]
    assert low <= summary["mean_speed"] <= high
    assert min(episode_seeds(100)) >= 1_000_000
    with pytest.raises(NavtacticError, match="at least 1"):
        episode_seeds(0)


def test_unknown_names_are_one_sentence():
    with pytest.raises(NavtacticError, match="unknown highway scenario"):
        make_env("autobahn")
    with pytest.raises(NavtacticError, match="unknown driver"):
        driver("rally")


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
