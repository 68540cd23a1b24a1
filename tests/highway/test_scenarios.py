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
