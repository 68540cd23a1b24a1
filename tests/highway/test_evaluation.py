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
