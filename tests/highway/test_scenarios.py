"""The highway scenarios: continuous actions everywhere (merge-v0 included), fixed observation ranges,
and unknown names in one sentence."""

from __future__ import annotations

import json

import numpy as np
import pytest

from navtactic.errors import NavtacticError
from navtactic.highway.drivers import driver
from navtactic.highway.scenarios import FEATURES, FEATURES_RANGE, SCENARIOS, make_env

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

DROP = {"route": {"net": "corridor-drop", "from": "ab", "to": "cd"}}


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_every_scenario_takes_continuous_actions(name):
    env = make_env(name, DROP if name == "corridor" else None)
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


def test_observation_ranges_do_not_follow_the_lane_count():
    ranges = []
    for lanes in (2, 5):
        env = make_env("highway-fast", {"lanes_count": lanes})
        env.reset(seed=0)
        env.step(np.zeros(2, dtype=np.float32))
        ranges.append(env.unwrapped.observation_type.features_range)
        env.close()
    assert ranges[0] == ranges[1] == FEATURES_RANGE


def test_unknown_names_are_one_sentence():
    with pytest.raises(NavtacticError, match="unknown highway scenario"):
        make_env("autobahn")
    with pytest.raises(NavtacticError, match="unknown driver"):
        driver("rally")


def test_the_corridor_takes_its_segments_in_place_of_a_route():
    """What the golden files store: the same config as the route gives, without the network."""
    from navtactic.highway.scenarios import resolved_config

    config = resolved_config("corridor", DROP)
    segments = {"corridor": json.loads(json.dumps(config["corridor"]))}
    assert resolved_config("corridor", segments) == config
    with pytest.raises(NavtacticError, match="a route or its segments"):
        resolved_config("corridor", {**DROP, **segments})
    with pytest.raises(NavtacticError, match="list of segment tables"):
        resolved_config("corridor", {"corridor": "ab"})


REGISTERED = [name for name, s in SCENARIOS.items() if s.env_id.startswith("navtactic/")]


@pytest.mark.parametrize("name", REGISTERED)
def test_every_registered_id_makes_its_scenario_and_passes_gymnasiums_checker(name):
    """``gymnasium.make(id)`` gives the scenario as documented (continuous actions at 5 Hz, the tactical
    reward, its traffic): the environment make_env gives, step for step; ``config=`` are its overrides."""
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    import navtactic.highway  # noqa: F401  (registers navtactic's ids)
    from navtactic.highway.reward import TERMS

    s = SCENARIOS[name]
    env, ours = gym.make(s.env_id), make_env(name)
    assert env.unwrapped.config == ours.unwrapped.config
    assert env.action_space == ours.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    assert env.unwrapped.config["policy_frequency"] == 5
    obs, info = env.reset(seed=3)
    np.testing.assert_array_equal(obs, ours.reset(seed=3)[0])
    assert set(info["rewards"]) == set(TERMS)
    behind = s.config.get("vehicles_behind")
    if behind is not None:
        ego = env.unwrapped.vehicle
        assert sum(v.position[0] < ego.position[0] for v in env.unwrapped.road.vehicles) == behind
    for _ in range(5):
        action = np.array([0.3, 0.05], dtype=np.float32)
        out, expected = env.step(action), ours.step(action)
        np.testing.assert_array_equal(out[0], expected[0])
        assert out[1:4] == expected[1:4] and out[4]["rewards"] == expected[4]["rewards"]
    smaller = gym.make(s.env_id, config={"vehicles_count": 3})
    assert smaller.unwrapped.config == make_env(name, {"vehicles_count": 3}).unwrapped.config
    check_env(gym.make(s.env_id), skip_render_check=True)


def test_a_plain_gymnasium_make_after_importing_the_package_gives_the_scenario():
    import subprocess
    import sys

    from tests.conftest import ROOT

    code = (
        "import gymnasium as gym, navtactic.highway\n"
        "env = gym.make('navtactic/highway-fast-v0')\n"
        "obs, info = env.reset(seed=0)\n"
        "c = env.unwrapped.config\n"
        "print(type(env.action_space).__name__, c['policy_frequency'], c['vehicles_count'], c['vehicles_behind'],"
        " sorted(info['rewards']))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["Box", "5", "20", "5", "['collision',", "'offroad',", "'progress']"]
