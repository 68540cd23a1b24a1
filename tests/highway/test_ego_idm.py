"""The ego's IDM+MOBIL re-tuned (the scenario config key ``ego_idm``, navtactic.highway.drivers.ego_idm): the same
drives on stock highway-env and on the batched simulator, a drive of its own, and bad values refused.

With the key absent, every golden record of tests/data/highway still holds (test_residual, test_golden)."""

from __future__ import annotations

import numpy as np
import pytest

from navtactic.errors import NavtacticError
from navtactic.highway.drivers import IDMDriver, ego_idm
from navtactic.highway.evaluation import evaluate
from navtactic.highway.sim.simulator import BatchedHighway

TUNED = {"time_wanted": 0.9, "distance_wanted": 7.0, "politeness": 0.3, "lane_change_min_acc_gain": 0.05}


def _drives(overrides: dict, simulator: str, episodes: int = 3) -> list:
    rows, _ = evaluate("highway-fast", IDMDriver(), episodes=episodes, seed=5, overrides=overrides, simulator=simulator)
    return rows


@pytest.mark.parametrize("tuning", [TUNED, {"target_share": 0.8}])
def test_a_retuned_ego_drives_the_batched_simulator_as_stock_highway_env(tuning):
    stock = _drives({"ego_idm": tuning, "duration": 12}, "stock")
    batched = _drives({"ego_idm": tuning, "duration": 12}, "batched")
    default = _drives({"duration": 12}, "batched")
    for s, b in zip(stock, batched, strict=True):
        assert s.steps == b.steps
        assert abs(s.mean_speed - b.mean_speed) <= 1e-6
        assert abs(s.progress_m - b.progress_m) <= 1e-4
        assert (s.collision, s.offroad, s.lane_changes) == (b.collision, b.offroad, b.lane_changes)
    # the tuning changes the drive: every episode's speed moves
    assert all(abs(b.mean_speed - d.mean_speed) > 1e-3 for b, d in zip(batched, default, strict=True))


def test_each_parameter_reaches_the_kernels():
    """Each key alone moves the batched drive of some of 64 episodes, the traffic's parameters staying."""

    def speeds(tuning: dict) -> np.ndarray:
        rows, _ = evaluate(
            "highway-fast", IDMDriver(), episodes=64, seed=7, overrides={"ego_idm": tuning}, simulator="batched"
        )
        return np.array([(r.mean_speed, r.lane_changes) for r in rows])

    base = speeds({})
    alone = {"time_wanted": 0.9, "distance_wanted": 7.0, "politeness": 1.0, "lane_change_min_acc_gain": 1.0}
    for key, value in {**alone, "target_share": 0.9}.items():
        assert np.abs(speeds({key: value}) - base).max() > 1e-6, key
    sim = BatchedHighway("highway-fast", 1, {"ego_idm": TUNED, "residual": 1.0})
    assert sim.idm_params[0].tolist() == BatchedHighway("highway-fast", 1).idm_params[0].tolist()
    assert sim.idm_params[1].tolist() == [0.9, 7.0, 0.3, 0.05, 1.0]


def test_absent_keys_are_highway_envs_own():
    from highway_env.vehicle.behavior import IDMVehicle

    tuning = ego_idm({"ego_idm": {"politeness": 0.5}})
    assert tuning == {
        "time_wanted": IDMVehicle.TIME_WANTED,
        "distance_wanted": IDMVehicle.DISTANCE_WANTED,
        "politeness": 0.5,
        "lane_change_min_acc_gain": IDMVehicle.LANE_CHANGE_MIN_ACC_GAIN,
        "target_share": 1.0,
    }


@pytest.mark.parametrize(
    "value,words",
    [
        ({"gap": 1}, "no parameter 'gap'"),
        ({"time_wanted": -1}, "at least 0"),
        ({"politeness": 1.5}, "up to 1"),
        ({"target_share": 0}, "above 0"),
        ({"target_share": 1.2}, "up to 1"),
        ({"time_wanted": "short"}, "not 'short'"),
        ({"time_wanted": True}, "not True"),
        (1.5, "a table"),
    ],
)
def test_a_bad_tuning_is_one_sentence(value, words):
    with pytest.raises(NavtacticError, match=words):
        BatchedHighway("highway-fast", 1, {"ego_idm": value})
