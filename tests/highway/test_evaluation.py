"""Highway evaluation: fixed seeds, the same rows for the same seeds, seeds disjoint from training's."""

from __future__ import annotations

import pytest

from navtactic.errors import NavtacticError
from navtactic.highway.drivers import driver
from navtactic.highway.evaluation import episode_seeds, evaluate

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def test_same_seeds_same_evaluation_and_disjoint_from_training_seeds():
    first, summary = evaluate("highway-fast", driver("idm"), episodes=2, seed=4)
    again, summary_again = evaluate("highway-fast", driver("idm"), episodes=2, seed=4)
    assert [r.to_dict() for r in first] == [r.to_dict() for r in again] and summary == summary_again
    low, high = summary["mean_speed_ci"]
    assert low <= summary["mean_speed"] <= high
    assert min(episode_seeds(100)) >= 1_000_000
    with pytest.raises(NavtacticError, match="at least 1"):
        episode_seeds(0)
