"""Cost parity with SUMO itself: libsumo findRoute (time, dijkstra) and sumolib getShortestPath (length)."""

from __future__ import annotations

import pytest

from navtactic.nav.bench import bench_routing


def check(name: str, queries: int) -> dict:
    r = bench_routing(name, queries=queries, seed=3, landmarks=4)
    assert r["queries"] == queries
    assert r["time_mismatches"] == 0, "time costs differ from libsumo findRoute (dijkstra)"
    assert r["length_mismatches"] == 0, "length costs differ from sumolib getShortestPath"
    assert r["internal_mismatches"] == 0
    assert r["cost_mismatches"] == 0
    # SUMO's own astar is no reference (slightly non-optimal on some networks), but it can never beat
    # an exact router: a cheaper SUMO astar route (or one where we found none) means ours is not optimal
    assert r["libsumo_astar_better"] == 0
    return r


def test_parity_small_real_network():
    check("bs3d", 150)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["DRT", "A10KW", "ingolstadt", "grid-20", "spider-12x20", "random-1000"])
def test_parity_more_networks(name):
    check(name, 300)
