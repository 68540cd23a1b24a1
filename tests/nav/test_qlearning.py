"""The thesis Q-learning router: A*'s cost on small networks, obstacles avoided, the nearest target."""

from __future__ import annotations

import numpy as np
import pytest

from navtactic.nav.graph import load_graph
from navtactic.nav.qlearning import QRouter
from navtactic.nav.router import Closures, Router


@pytest.mark.parametrize("metric", ["time", "length"])
def test_q_reaches_astar_cost_on_grid(metric):
    g = load_graph("grid-5")
    astar, q = Router(g, metric), QRouter(g, metric, seed=0)
    target = g.index["D4E4"]
    table = q.train([target])
    usable = [int(i) for i in np.flatnonzero(g.usable) if i != target]
    optimal = 0
    for s in usable:
        path = q.greedy(table, s)
        ref = astar.indices(s, target)[0]
        if path.size:
            optimal += q.path_cost(path) == pytest.approx(ref)
    assert optimal >= 0.9 * len(usable)


def test_q_obstacle_and_nearest_target(nets):
    g = load_graph(nets["detour"])
    q = QRouter(g, "time", seed=1, epochs=20)  # 6 edges: one pass of starts is only 6 walks
    assert q.route("a", "out").edges == Router(g, "time").route("a", "out").edges == ["a", "d", "e", "out"]
    assert q.route("a", "out", Closures.parse(["d"], g)).edges == ["a", "b", "c", "out"]
    assert q.route("a", ["c", "out"]).edges == ["a", "b", "c"]  # c is nearer than out


def test_q_same_seed_same_table(nets):
    g = load_graph(nets["detour"])
    a = QRouter(g, "time", seed=3).train([g.index["out"]]).q
    b = QRouter(g, "time", seed=3).train([g.index["out"]]).q
    assert np.array_equal(a, b)
