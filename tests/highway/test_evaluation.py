"""Highway evaluation: fixed seeds, the same rows for the same seeds, seeds disjoint from training's."""

from __future__ import annotations

import pytest

from navtactic.errors import NavtacticError
from navtactic.highway.drivers import IDMDriver
from navtactic.highway.evaluation import episode_seeds, evaluate

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def test_same_seeds_same_evaluation_and_disjoint_from_training_seeds():
    first, summary = evaluate("highway-fast", IDMDriver(), episodes=2, seed=4)
    again, summary_again = evaluate("highway-fast", IDMDriver(), episodes=2, seed=4)
    assert [r.to_dict() for r in first] == [r.to_dict() for r in again] and summary == summary_again
    low, high = summary["mean_speed_ci"]
    assert low <= summary["mean_speed"] <= high
    assert min(episode_seeds(100)) >= 1_000_000
    with pytest.raises(NavtacticError, match="at least 1"):
        episode_seeds(0)


@pytest.mark.parametrize("simulator", ["stock", "batched"])
def test_collisions_and_leaving_the_road_are_counted_apart(simulator):
    """An episode that leaves the road is no collision, one that crashes on the road is not off it: each
    row and summary counts them apart (stock run_episode and the batched run_episodes)."""
    from tests.highway.golden import Steady

    rows, summary = evaluate(
        "highway-fast", Steady([0.0, 1.0]), 3, overrides={"initial_lane_id": 2}, simulator=simulator
    )
    assert [(r.offroad, r.collision) for r in rows] == [(True, False)] * 3
    assert (summary["offroad_rate"], summary["collision_rate"]) == (1.0, 0.0)
    rows, summary = evaluate("highway-fast", Steady([1.0, 0.0]), 3, simulator=simulator)  # flat out: it rear-ends
    assert [(r.offroad, r.collision) for r in rows] == [(False, True)] * 3
    assert (summary["offroad_rate"], summary["collision_rate"]) == (0.0, 1.0)


NO_REWARD = {"collision_cost": 0.0, "offroad_cost": 0.0, "progress_weight": 0.0}
"""Every weight of the tactical reward at 0: the reward pays nothing, for anything."""


@pytest.mark.parametrize(
    "scenario, action, overrides, ending",
    [
        ("highway-fast", [1.0, 0.0], {}, "collision"),  # flat out: it rear-ends
        ("highway-fast", [0.0, 1.0], {"initial_lane_id": 2}, "offroad"),  # steered off the right edge
        ("corridor", None, {"route": {"net": "corridor-drop", "from": "ab", "to": "cd"}}, "completed"),  # IDM+MOBIL
        ("corridor", [0.0, 0.0], {"route": {"net": "corridor-drop", "from": "ab", "to": "cd"}}, "collision"),
    ],
)
def test_what_an_evaluation_counts_is_the_simulators_state_not_the_reward(scenario, action, overrides, ending):
    """With every reward weight at 0 both simulators still count the same collisions, off-road ends and completed
    routes, on the same steps, as the stock simulator with the reward's default weights."""
    from tests.highway.golden import Steady

    def policy():
        return IDMDriver() if action is None else Steady(action)

    def endings(rows):
        return [(r.collision, r.offroad, r.route_completed, r.steps) for r in rows]

    paid, _ = evaluate(scenario, policy(), 2, overrides=overrides)
    names = {"collision": (True, False), "offroad": (False, True), "completed": (False, False)}
    assert [row[:2] for row in endings(paid)] == [names[ending]] * 2
    assert [row[2] for row in endings(paid)] == [ending == "completed" if scenario == "corridor" else None] * 2
    for simulator in ("stock", "batched"):
        rows, summary = evaluate(scenario, policy(), 2, overrides={**overrides, **NO_REWARD}, simulator=simulator)
        assert [r.episode_return for r in rows] == [0.0, 0.0], simulator
        assert endings(rows) == endings(paid), simulator
        assert summary["collision_rate"] == float(ending == "collision"), simulator
