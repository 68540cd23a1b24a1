"""The corridor of a route: lanes for the class only, highway-env's lane order, continuing lanes from
SUMO's connections, and refusals of routes a corridor cannot follow."""

from __future__ import annotations

import pytest

from navtactic.errors import NavtacticError
from navtactic.nav.corridor import corridor
from navtactic.nav.graph import load_graph


@pytest.fixture(scope="module")
def graph():
    from navtactic.nav.networks import resolve_network

    return load_graph(resolve_network("corridor-drop"))


def test_segments_of_a_route_with_a_lane_drop(graph):
    ab, bc, cd = corridor(graph, ["ab", "bc", "cd"])
    assert [s.edge for s in (ab, bc, cd)] == ["ab", "bc", "cd"]
    assert (ab.speed_limit, bc.speed_limit, cd.speed_limit) == (30.0, 25.0, 20.0)
    assert 400 < ab.length < 420 and 270 < bc.length < 300 and 480 < cd.length < 510
    # ab has four SUMO lanes, the rightmost a sidewalk: three lanes for cars
    assert (ab.lanes, bc.lanes, cd.lanes) == (3, 3, 2)
    # SUMO's lane 1 of ab (its rightmost car lane) is highway-env's lane 2, and goes on to bc's rightmost
    assert ab.continues == {0: (0,), 1: (1,), 2: (2,)}
    # bc's leftmost lane (SUMO lane 2) ends at C; the others shift onto cd's two lanes
    assert bc.continues == {1: (0,), 2: (1,)}
    assert cd.continues == {0: (), 1: ()}


def test_a_corridor_turning_off_keeps_the_lanes_that_lead_there(graph):
    ab, bx = corridor(graph, ["ab", "bx"])
    assert ab.continues == {2: (0,)} and bx.lanes == 1


@pytest.mark.parametrize(
    "edges,words",
    [
        (["ab", "cd"], "not connected"),
        (["ab", "zz"], "not an edge"),
        ([], "at least one edge"),
    ],
)
def test_routes_a_corridor_cannot_follow(graph, edges, words):
    with pytest.raises(NavtacticError, match=words):
        corridor(graph, edges)


def test_an_edge_of_no_car_lane_is_refused(graph):
    with pytest.raises(NavtacticError, match="cx has no lane that vehicle class passenger may use"):
        corridor(graph, ["bc", "cx"])
