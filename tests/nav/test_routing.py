"""Routing on small hand-written networks with known answers, and A* = ALT = Dijkstra on generated ones."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sumolib

from navtactic.errors import NavtacticError, NoRouteError
from navtactic.nav.graph import load_graph
from navtactic.nav.router import Closures, Router
from tests.nav.conftest import edge_sum


@pytest.mark.parametrize("algo", ["astar", "alt", "dijkstra"])
def test_known_shortest_and_fastest(nets, algo):
    g = load_graph(nets["plain"])
    by_length = Router(g, "length").route("a", "out", algo)
    by_time = Router(g, "time").route("a", "out", algo)
    assert by_length.edges == ["a", "b", "c", "out"]  # short but slow (10 m/s)
    assert by_time.edges == ["a", "d", "e", "out"]  # long but fast (30 m/s)
    # no junction lanes: the cost is exactly the edges, first and last counted in full
    assert by_length.cost == pytest.approx(edge_sum(nets["plain"], by_length.edges, "length"), abs=1e-9)
    assert by_time.cost == pytest.approx(edge_sum(nets["plain"], by_time.edges, "time"), abs=1e-9)


def test_turn_restriction_forces_detour(nets):
    g = load_graph(nets["noleft"])
    r = Router(g, "length").route("a", "out")
    assert r.edges == ["a", "d", "e", "out"]
    assert r.cost == pytest.approx(edge_sum(nets["noleft"], r.edges, "length"), abs=1e-9)


def test_junction_lanes_cost_and_models(nets):
    g = load_graph(nets["detour"])
    plain = edge_sum(nets["detour"], ["a", "b", "c", "out"], "length")
    first = Router(g, "length", junctions="first").route("a", "out")
    cheapest = Router(g, "length", junctions="cheapest").route("a", "out")
    none = Router(g, "length", junctions="none").route("a", "out")
    assert none.cost == pytest.approx(plain)
    assert cheapest.cost > plain and first.cost >= cheapest.cost
    # sumolib's getShortestPath takes the cheapest via lanes: the same cost as our "cheapest" model
    net = sumolib.net.readNet(str(nets["detour"]), withInternal=True, maxcache=0)
    _, ref = net.getShortestPath(net.getEdge("a"), net.getEdge("out"), vClass="passenger", withInternal=True)
    assert cheapest.cost == pytest.approx(ref, abs=1e-9)


def test_vehicle_class_filters_edges(nets):
    car = Router(load_graph(nets["plain"]), "length")
    bus = Router(load_graph(nets["plain"], vclass="bus"), "length")
    assert "bus" not in car.route("a", "out").edges
    assert bus.route("a", "out").edges == ["a", "bus", "out"]
    with pytest.raises(NavtacticError, match="may not be used"):
        car.route("a", "bus")


def test_closures_edges_lanes_junctions_and_reopen(nets):
    g = load_graph(nets["detour"])
    r = Router(g, "length")
    base = r.route("a", "out").edges
    assert base == ["a", "b", "c", "out"]
    closures = Closures.parse(["b"], g)
    assert r.route("a", "out", closures=closures).edges == ["a", "d", "e", "out"]
    closures.remove("b")
    assert r.route("a", "out", closures=closures).edges == base
    # only lane b_1 turns left onto c: closing it cuts b -> c, closing b_0 changes nothing
    assert r.route("a", "out", closures=Closures.parse(["b_1"], g)).edges == ["a", "d", "e", "out"]
    assert r.route("a", "out", closures=Closures.parse(["b_0"], g)).edges == base
    assert r.route("a", "out", closures=Closures.parse(["junction:C"], g)).edges == ["a", "d", "e", "out"]
    with pytest.raises(NoRouteError):
        r.route("a", "out", closures=Closures.parse(["junction:E"], g))
    with pytest.raises(NavtacticError, match="cannot close"):
        Closures.parse(["nope"], g)
    with pytest.raises(NavtacticError, match="no lane 5"):
        Closures.parse(["b_5"], g)


def test_replan_from_current_edge(nets):
    g = load_graph(nets["detour"])
    r = Router(g, "length")
    # on b with c closed ahead: b only leads to c, so there is no route (a clear answer)
    with pytest.raises(NoRouteError):
        r.replan("b", "out", Closures.parse(["c"], g))
    # the car's own edge counts as open even when closed behind it
    assert r.replan("b", "out", Closures.parse(["b"], g)).edges == ["b", "c", "out"]
    assert r.replan("a", "out", Closures.parse(["c"], g)).edges == ["a", "d", "e", "out"]


@pytest.mark.parametrize("name", ["grid-5", "spider-6x5", "random-50"])
@pytest.mark.parametrize("metric", ["time", "length"])
def test_astar_and_alt_equal_dijkstra_on_generated(name, metric):
    g = load_graph(name)
    r = Router(g, metric, landmarks=4, seed=1)
    rng = np.random.default_rng(0)
    ids = np.flatnonzero(g.usable)
    found = 0
    for _ in range(150):
        a, b = (int(x) for x in rng.choice(ids, 2))
        if a == b:
            continue
        ref, ref_settled, _ = r.indices(a, b, "dijkstra")
        for algo in ("astar", "alt"):
            cost, settled, path = r.indices(a, b, algo)
            assert (math.isinf(ref) and math.isinf(cost)) or cost == pytest.approx(ref, rel=1e-12, abs=1e-9)
            assert settled <= ref_settled
            if path.size:
                assert path[0] == a and path[-1] == b
                total = r.edge_cost[a] + sum(
                    r.arc_cost[np.flatnonzero(g.head[g.indptr[u] : g.indptr[u + 1]] == v)[0] + g.indptr[u]]
                    for u, v in zip(path[:-1], path[1:], strict=True)
                )
                assert total == pytest.approx(cost)
        found += math.isfinite(ref)
    assert found > 50


def test_work_arrays_reused_across_queries_and_stamp_wraparound():
    """The work arrays are never cleared; a query's stamp tells fresh entries from stale ones, and when
    the stamp nears the int32 limit the arrays are reset. Answers must not depend on earlier queries."""
    from navtactic.nav.search import STAMP, STAMP_LIMIT

    g = load_graph("grid-5")
    rng = np.random.default_rng(5)
    ids = np.flatnonzero(g.usable)
    pairs = [tuple(int(x) for x in rng.choice(ids, 2, replace=False)) for _ in range(40)]
    fresh = [Router(g, "time").indices(a, b, "astar") for a, b in pairs]  # a new router per query
    r = Router(g, "time")
    r.indices(*pairs[-1], "dijkstra")  # leaves most entries stamped 1, from another pair
    r._ints[STAMP] = STAMP_LIMIT - 1  # the next query wraps around to stamp 1
    for (cost, settled, path), (a, b) in zip(fresh, pairs, strict=True):
        got = r.indices(a, b, "astar")
        assert got[0] == cost and got[1] == settled and got[2].tolist() == path.tolist()
    assert r._ints[STAMP] == len(pairs)
