"""What a policy does (navtactic.highway.behaviour): overtakes, lane changes and time headway of known situations.

That stock highway-env and the batched simulator give the same figures is tested with the episode rows
(tests/highway/sim/test_vector.py)."""

from __future__ import annotations

import numpy as np
import pytest

from navtactic.highway.behaviour import Behaviour, step_measures


def _one(x_before, x, lanes, vehicles, forward=20.0, lateral=0.0):
    return step_measures(
        np.array([x_before], dtype=float),
        np.array([x], dtype=float),
        np.array([lanes]),
        np.array([vehicles]),
        np.array([0]),
        5.0,
        np.array([forward]),
        np.array([lateral]),
    )


def test_a_vehicle_the_ego_passes_is_an_overtake_and_the_car_ahead_gives_the_headway():
    # slots: the ego, a car ahead in its lane, a car beside it that it passes, a car far ahead, a road object
    overtakes, changing, headway = _one(
        [0.0, 35.0, 3.0, 300.0, 10.0], [4.0, 39.0, 3.5, 304.0, 10.0], [1, 1, 0, 1, 1], vehicles=4
    )
    assert overtakes[0] == 1
    assert not changing[0]
    assert headway[0] == pytest.approx((39.0 - 4.0 - 5.0) / 20.0)  # the object ahead in its lane is no car


def test_no_vehicle_ahead_in_range_or_standing_still_gives_no_headway_and_sideways_motion_is_a_lane_change():
    _, changing, headway = _one([0.0, 150.0], [4.0, 154.0], [1, 1], vehicles=2, lateral=-0.8)
    assert np.isnan(headway[0]) and changing[0]
    _, _, headway = _one([0.0, 20.0], [0.0, 20.0], [1, 1], vehicles=2, forward=0.5)
    assert np.isnan(headway[0])
    overtakes, _, _ = _one([0.0, -10.0], [4.0, 8.0], [1, 1], vehicles=2)  # passed by a car: no overtake
    assert overtakes[0] == 0


def test_lane_changes_count_changes_within_a_road_not_a_new_road():
    b = Behaviour(2)
    measures = (np.array([0, 1]), np.array([False, True]), np.array([2.0, np.nan]))
    for roads, lanes in (([0, 0], [1, 1]), ([0, 0], [2, 1]), ([1, 0], [5, 0]), ([1, 0], [6, 0])):
        b.add(np.array([0, 1]), measures, np.array(roads), np.array(lanes))
    first, second = b.figures(0), b.figures(1)
    assert first == {"lane_changes": 2, "lane_change_share": 0.0, "overtakes": 0, "mean_headway_s": 2.0}
    assert second == {"lane_changes": 1, "lane_change_share": 1.0, "overtakes": 4, "mean_headway_s": None}


DROP = {"route": {"net": "corridor-drop", "from": "ab", "to": "cd"}}


def _kind(ego, other, vehicles=2):
    """collision_kind of the ego (slot 0) and one other slot that crashed with it, each (x, y, heading, speed)."""
    from navtactic.highway.behaviour import collision_kind

    x, y, heading, speed = (np.array([e, o], dtype=float) for e, o in zip(ego, other, strict=True))
    return collision_kind(x, y, heading, speed, np.array([1, 1]), vehicles, 0)


def test_who_hit_whom_from_where_the_two_stand_and_who_moved_across():
    assert _kind((100, 4, 0, 25), (104.5, 4.3, 0, 20)) == "rear-end"  # ahead in the ego's lane: the ego ran into it
    assert _kind((100, 4, 0, 20), (95.5, 3.9, 0, 28)) == "rear-ended"  # behind in the ego's lane: it ran into the ego
    # side contact: the ego steers right (y grows) towards a car a lane over, which keeps its lane
    assert _kind((100, 4, 0.05, 25), (101, 6.5, 0, 24)) == "side, the ego's move"
    assert _kind((100, 4, 0, 25), (101, 6.5, -0.05, 24)) == "side, the other's move"  # it moved over onto the ego
    assert _kind((100, 4, 0, 25), (104, 4, 0, 0), vehicles=1) == "obstacle"  # slot 1 is a road object
    from navtactic.highway.behaviour import collision_kind

    lone = collision_kind(*(np.array([1.0, 2.0]) for _ in range(4)), np.array([1, 0]), 2, 0)
    assert lone == "unknown"  # no other slot crashed


@pytest.mark.parametrize(
    "scenario, action, overrides, kind",
    [
        ("highway-fast", [1.0, 0.0], {}, ["rear-end"] * 3),  # flat out in its lane
        # at 25 m/s in the lane that ends, on an empty road: into the lane's end
        ("corridor", [0.0, 0.0], {**DROP, "initial_lane_id": 0, "vehicles_count": 0}, ["obstacle"] * 3),
        # in traffic: other cars changing lanes run into its side (one seed rear-ends a car ahead)
        ("corridor", [0.0, 0.0], {**DROP, "initial_lane_id": 0}, ["rear-end", *["side, the other's move"] * 2]),
    ],
)
def test_both_simulators_say_who_hit_whom_alike(scenario, action, overrides, kind):
    from navtactic.highway.drivers import ConstantAction
    from navtactic.highway.evaluation import evaluate

    stock, _ = evaluate(scenario, ConstantAction(action), 3, overrides=overrides)
    batched, _ = evaluate(scenario, ConstantAction(action), 3, overrides=overrides, simulator="batched")
    assert [r.collision_kind for r in stock] == [r.collision_kind for r in batched] == kind
