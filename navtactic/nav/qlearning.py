"""The thesis's tabular Q-learning router (sections 2.2.1 and 3.2) over the compiled edge graph.

Q holds one value per arc (edge -> next edge). Training follows the thesis: every usable edge is used
once as a start (per epoch), a uniform random walk of at most 500 steps runs from it, and when it
reaches a target the walked path is propagated backwards, ``Q(s, a) = γ^w · (100 if a reaches a
target else max Q(s', ·))`` with γ = 0.8. Entering a closed edge (an obstacle) is worth -100 and ends
the walk. ``discount="step"`` is the thesis (w = 1: fewest edges); ``discount="cost"`` (default)
discounts by the arc's cost over the mean arc cost, so the greedy route minimises cost, as A* does.
Several targets are allowed: the greedy route goes to the nearest one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from navtactic.errors import NavtacticError, NoRouteError
from navtactic.nav.graph import RoadGraph
from navtactic.nav.options import QLearningOptions
from navtactic.nav.router import Closures, Route
from navtactic.seeding import check_seed

REWARD = 100.0
OBSTACLE = -100.0


@njit(cache=True)
def _train(indptr, head, weight, arc_open, is_target, blocked, gamma, max_steps, starts, seed, q):
    np.random.seed(seed)
    path = np.empty(max_steps, dtype=np.int64)
    found = 0
    for s in starts:
        cur = s
        length = 0
        reached = False
        for _ in range(max_steps):
            lo, hi = indptr[cur], indptr[cur + 1]
            if hi == lo:
                break
            k = lo + np.random.randint(hi - lo)
            if arc_open[k] == 0:
                continue
            v = head[k]
            if blocked[v]:
                q[k] = OBSTACLE  # an obstacle: negative reward, the walk ends here
                break
            path[length] = k
            length += 1
            if is_target[v]:
                reached = True
                break
            cur = v
        if not reached:
            continue
        found += 1
        for i in range(length - 1, -1, -1):  # propagate the walked path backwards (thesis 3.2)
            k = path[i]
            v = head[k]
            if is_target[v]:
                best = REWARD
            else:
                best = 0.0
                for j in range(indptr[v], indptr[v + 1]):
                    if q[j] > best:
                        best = q[j]
            q[k] = gamma ** weight[k] * best
    return found


@njit(cache=True)
def _greedy(indptr, head, q, is_target, source, max_len):
    path = np.empty(max_len, dtype=np.int64)
    seen = np.zeros(indptr.shape[0] - 1, dtype=np.uint8)
    cur = source
    path[0] = cur
    n = 1
    seen[cur] = 1
    while not is_target[cur] and n < max_len:
        best, arg = 0.0, -1
        for k in range(indptr[cur], indptr[cur + 1]):
            if q[k] > best:
                best, arg = q[k], k
        if arg < 0:
            return path[:0]
        cur = head[arg]
        if seen[cur]:
            return path[:0]  # a loop: the greedy route does not reach a target
        seen[cur] = 1
        path[n] = cur
        n += 1
    return path[:n] if is_target[cur] else path[:0]


@dataclass
class QTable:
    q: np.ndarray
    targets: np.ndarray
    train_seconds: float
    walks_found: int


_DEFAULTS = QLearningOptions.defaults()


class QRouter:
    """Tabular Q routing on a RoadGraph for one metric (the metric sets the cost-aware discount)."""

    def __init__(
        self,
        graph: RoadGraph,
        metric: str = "time",
        gamma: float = _DEFAULTS["gamma"],
        max_steps: int = _DEFAULTS["max_steps"],
        epochs: int = _DEFAULTS["epochs"],
        discount: str = _DEFAULTS["discount"],
        seed: int = 0,
    ) -> None:
        check_seed(seed, "seed")
        if discount not in ("cost", "step"):
            raise NavtacticError(f"discount must be cost or step, not {discount!r}.")
        self.graph, self.metric, self.gamma, self.max_steps = graph, metric, gamma, max_steps
        self.epochs, self.seed = epochs, seed
        self.edge_cost = graph.edge_cost(metric)
        self.arc_cost = graph.arc_cost(metric)
        mean = float(self.arc_cost.mean()) if graph.n_arcs else 1.0
        self.weight = self.arc_cost / mean if discount == "cost" else np.ones(graph.n_arcs)

    def train(self, targets: list[int], closures: Closures | None = None) -> QTable:
        g = self.graph
        edge_open, arc_open = closures.masks(g) if closures else (g.usable.astype(np.uint8), None)
        if arc_open is None:
            arc_open = np.ones(g.n_arcs, dtype=np.uint8)
        is_target = np.zeros(g.n_edges, dtype=np.bool_)
        is_target[targets] = True
        blocked = ~edge_open.astype(bool)
        q = np.zeros(g.n_arcs)
        rng = np.random.default_rng(self.seed)
        t0 = time.perf_counter()
        found = 0
        for epoch in range(self.epochs):
            starts = rng.permutation(np.flatnonzero(g.usable & ~blocked))
            found += _train(
                g.indptr,
                g.head,
                self.weight,
                arc_open,
                is_target,
                blocked,
                self.gamma,
                self.max_steps,
                starts,
                self.seed * 1000 + epoch,
                q,
            )
        return QTable(q, np.asarray(targets), time.perf_counter() - t0, found)

    def greedy(self, table: QTable, source: int) -> np.ndarray:
        is_target = np.zeros(self.graph.n_edges, dtype=np.bool_)
        is_target[table.targets] = True
        return _greedy(self.graph.indptr, self.graph.head, table.q, is_target, source, self.graph.n_edges + 1)

    def path_cost(self, path: np.ndarray) -> float:
        g = self.graph
        total = float(self.edge_cost[path[0]])
        for u, v in zip(path[:-1], path[1:], strict=True):
            lo = g.indptr[u]
            total += float(self.arc_cost[lo + np.flatnonzero(g.head[lo : g.indptr[u + 1]] == v)[0]])
        return total

    def route(self, source: str, target: str | list[str], closures: Closures | None = None) -> Route:
        """Train for the target(s), then follow the greedy Q route from ``source``."""
        g = self.graph
        s = g.edge(source, "start edge")
        targets = [g.edge(t, "target edge") for t in ([target] if isinstance(target, str) else target)]
        if s in targets:
            raise NavtacticError(f"start and target are the same edge ({source}); give two different edges.")
        table = self.train(targets, closures)
        path = self.greedy(table, s)
        if path.size == 0:
            raise NoRouteError(
                f"no route: the greedy Q route from {source} reaches no target "
                f"({table.walks_found} training walks found one)."
            )
        return Route([g.edge_ids[i] for i in path], self.path_cost(path), int(path.size), self.metric, "qlearning")


def q_report(
    spec: str, targets: int = 5, seed: int = 0, metric: str = "time", discount: str = "cost", epochs: int = 1
) -> dict:
    """For random targets: share of starts whose greedy Q route arrives, share of those at A*'s cost,
    training time and per-query time of Q and of A*, on the same starts."""
    import math

    from navtactic.nav.graph import load_graph
    from navtactic.nav.router import Router

    g = load_graph(spec)
    astar = Router(g, metric)
    qr = QRouter(g, metric, discount=discount, epochs=epochs, seed=seed)
    rng = np.random.default_rng(seed)
    usable = np.flatnonzero(g.usable)
    reach = arrive = optimal = 0
    train_s = q_s = a_s = 0.0
    qr.greedy(qr.train([int(usable[0])]), int(usable[1]))  # compile
    for t in rng.choice(usable, size=min(targets, usable.size), replace=False):
        table = qr.train([int(t)])
        train_s += table.train_seconds
        for s in usable:
            if s == t:
                continue
            t0 = time.perf_counter()
            ref, _, _ = astar.indices(int(s), int(t), "astar")
            a_s += time.perf_counter() - t0
            if not math.isfinite(ref):
                continue
            reach += 1
            t0 = time.perf_counter()
            path = qr.greedy(table, int(s))
            q_s += time.perf_counter() - t0
            if path.size:
                arrive += 1
                optimal += math.isclose(qr.path_cost(path), ref, rel_tol=1e-9, abs_tol=1e-6)
    return {
        "network": str(spec),
        "targets": int(min(targets, usable.size)),
        "starts": reach,
        "discount": discount,
        "epochs": epochs,
        "metric": metric,
        "arrive_share": arrive / max(reach, 1),
        "optimal_share_of_arrived": optimal / max(arrive, 1),
        "train_s_per_target": train_s / max(targets, 1),
        "q_query_ms": 1e3 * q_s / max(reach, 1),
        "astar_query_ms": 1e3 * a_s / max(reach, 1),
    }
