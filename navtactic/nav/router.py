"""Routing on a compiled road graph: the Route answer, closures of edges, lanes and junctions, re-planning."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass, field

import numpy as np

from navtactic.errors import NavtacticError, NoRouteError
from navtactic.nav.graph import RoadGraph, check_metric
from navtactic.nav.search import layout, one_to_all, pack, query, reverse_csr
from navtactic.seeding import check_seed

ALGOS = ("astar", "dijkstra", "alt")
MODES = {"dijkstra": 0, "astar": 1, "alt": 2}


@dataclass(slots=True)
class Route:
    """A route as SUMO edge ids, with its cost under the metric and the nodes the search settled."""

    edges: list[str]
    cost: float
    settled: int
    metric: str
    algo: str

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Closures:
    """What is closed: whole edges, single lanes (``edge_index`` ids) and whole junctions."""

    edges: set[str] = field(default_factory=set)
    lanes: set[str] = field(default_factory=set)
    junctions: set[str] = field(default_factory=set)

    @classmethod
    def parse(cls, items: Iterable[str], graph: RoadGraph) -> Closures:
        """Read closure ids: an edge id, a lane id (``edge_2``) or ``junction:ID``."""
        out = cls()
        for item in items:
            out.add(item, graph)
        return out

    def add(self, item: str, graph: RoadGraph) -> None:
        if item.startswith("junction:"):
            jid = item.split(":", 1)[1]
            if jid not in graph.junction_ids:
                raise NavtacticError(f"cannot close junction {jid}: it is not a junction of the network.")
            self.junctions.add(jid)
        elif item in graph.index:
            self.edges.add(item)
        else:
            base, _, lane = item.rpartition("_")
            if base in graph.index and lane.isdigit():
                i = graph.index[base]
                if int(lane) >= graph.lane_ptr[i + 1] - graph.lane_ptr[i]:
                    raise NavtacticError(f"cannot close lane {item}: edge {base} has no lane {lane}.")
                self.lanes.add(item)
            else:
                try:
                    graph.edge(item, "closed edge")
                except NavtacticError as exc:
                    raise NavtacticError(f"cannot close {item}: {exc}") from None

    def remove(self, item: str) -> None:
        """Reopen an edge, lane or junction (unknown items are ignored)."""
        if item.startswith("junction:"):
            self.junctions.discard(item.split(":", 1)[1])
        self.edges.discard(item)
        self.lanes.discard(item)

    def __bool__(self) -> bool:
        return bool(self.edges or self.lanes or self.junctions)

    def masks(self, graph: RoadGraph) -> tuple[np.ndarray, np.ndarray]:
        """(edge_open, arc_open) as uint8 arrays for the search."""
        edge_open = graph.usable.astype(np.uint8)
        arc_open = np.ones(graph.n_arcs, dtype=np.uint8)
        for e in self.edges:
            edge_open[graph.index[e]] = 0
        lane_open = graph.lane_allowed.copy()
        touched = set()
        for item in self.lanes:
            base, _, lane = item.rpartition("_")
            i = graph.index[base]
            lane_open[graph.lane_ptr[i] + int(lane)] = False
            touched.add(i)
        if touched:
            tails = graph.tails()
            for i in touched:
                if not lane_open[graph.lane_ptr[i] : graph.lane_ptr[i + 1]].any():
                    edge_open[i] = 0
            arcs = np.flatnonzero(np.isin(tails, list(touched)) | np.isin(graph.head, list(touched)))
            for k in arcs:
                a, b = int(tails[k]), int(graph.head[k])
                ok = False
                for c in range(graph.conn_ptr[k], graph.conn_ptr[k + 1]):
                    if (
                        lane_open[graph.lane_ptr[a] + graph.conn_from_lane[c]]
                        and lane_open[graph.lane_ptr[b] + graph.conn_to_lane[c]]
                    ):
                        ok = True
                        break
                arc_open[k] = ok
        if self.junctions:
            jset = {graph.junction_ids.index(j) for j in self.junctions}
            through = np.isin(graph.to_junction, list(jset))
            arc_open[through[graph.tails()]] = 0
        return edge_open, arc_open


class Router:
    """Exact routing for one metric over a RoadGraph; holds reusable workspaces and landmarks."""

    def __init__(
        self,
        graph: RoadGraph,
        metric: str = "time",
        junctions: str | None = None,
        landmarks: int = 0,
        seed: int = 0,
    ) -> None:
        check_metric(metric)
        check_seed(seed, "seed")
        self.graph = graph
        self.metric = metric
        self.edge_cost = graph.edge_cost(metric)
        self.arc_cost = graph.arc_cost(metric, junctions)
        self._xy = np.ascontiguousarray(graph.end_xy)
        self.scale = self._admissible_scale()
        self._open = (graph.usable.astype(np.uint8), np.ones(graph.n_arcs, dtype=np.uint8))
        self._opens = np.concatenate(self._open)
        # plain-Python views for the per-query checks (cheaper than indexing numpy arrays)
        self._index = graph.index
        self._ids = graph.edge_ids
        self._usable = bytes(self._open[0])
        empty = np.zeros((0, graph.n_edges))
        self.landmarks = 0
        self._pack(empty, empty)
        if landmarks > 0:
            self._pack(*self._landmarks(landmarks, seed))

    def _pack(self, lm_from: np.ndarray, lm_to: np.ndarray) -> None:
        g = self.graph
        self._ints, self._floats = pack(
            g.indptr, g.head, self.arc_cost, self.edge_cost, self._xy, self.scale, lm_from, lm_to
        )
        self.landmarks = lm_from.shape[0]
        self._path_off = layout(g.n_edges, g.n_arcs, self.landmarks)["i:path"][0]

    def _admissible_scale(self) -> float:
        """Largest c with arc_cost >= c * |end(p) - end(q)| for every arc: the straight-line heuristic."""
        tails = self.graph.tails()
        d = np.linalg.norm(self._xy[tails] - self._xy[self.graph.head], axis=1)
        ok = d > 1e-9
        if not ok.any():
            return 0.0
        return float(np.min(self.arc_cost[ok] / d[ok])) * (1.0 - 1e-9)

    def _landmarks(self, count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """Farthest-point landmarks; d(L, v) forward and d(v, L) on the reversed graph."""
        g = self.graph
        edge_open, arc_open = self._open
        rev_indptr, rev_head, rev_arc = reverse_csr(g.indptr, g.head)
        rev_w = self.arc_cost[rev_arc]
        rev_open = arc_open[rev_arc]
        rng = np.random.default_rng(seed)
        candidates = np.flatnonzero(g.usable)
        lm_from = np.full((count, g.n_edges), np.inf)
        lm_to = np.full((count, g.n_edges), np.inf)
        start = int(rng.choice(candidates))
        dist = np.empty(g.n_edges)
        one_to_all(g.indptr, g.head, self.arc_cost, arc_open, edge_open, start, dist)
        score = np.where(np.isfinite(dist), dist, -1.0)
        current = int(np.argmax(score))
        spread = np.full(g.n_edges, np.inf)
        for k in range(count):
            one_to_all(g.indptr, g.head, self.arc_cost, arc_open, edge_open, current, lm_from[k])
            one_to_all(rev_indptr, rev_head, rev_w, rev_open, edge_open, current, lm_to[k])
            both = lm_from[k] + lm_to[k]
            spread = np.minimum(spread, np.where(np.isfinite(both), both, -1.0))
            spread[current] = -1.0
            current = int(np.argmax(spread))
        return lm_from, lm_to

    def route(
        self,
        source: str,
        target: str,
        algo: str = "astar",
        closures: Closures | None = None,
        masks: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Route:
        """The optimal route from the start edge to the target edge (both counted in full)."""
        mode = MODES.get(algo)
        if mode is None:
            raise NavtacticError(f"algorithm must be one of {', '.join(ALGOS)}, not {algo!r}.")
        g = self.graph
        s = self._index.get(source)
        if s is None:
            s = g.edge(source, "start edge")
        t = self._index.get(target)
        if t is None:
            t = g.edge(target, "target edge")
        usable = self._usable
        if not (usable[s] and usable[t]):
            role, i = ("start", s) if not usable[s] else ("target", t)
            raise NavtacticError(f"{role} edge {g.edge_ids[i]} may not be used by vehicle class {g.vclass}.")
        if s == t:
            raise NavtacticError(f"start and target are the same edge ({source}); give two different edges.")
        opens = self._opens
        if masks is None and closures:
            masks = closures.masks(g)
        if masks is not None:
            edge_open, arc_open = masks
            for role, i in (("start", s), ("target", t)):
                if not edge_open[i]:
                    raise NoRouteError(f"no route: the {role} edge {g.edge_ids[i]} is closed.")
            opens = np.concatenate((edge_open, arc_open)).astype(np.uint8, copy=False)
        if mode == 2 and not self.landmarks:
            self._pack(*self._landmarks(16, 0))
        cost, settled, count = query(self._ints, self._floats, opens, s, t, mode)
        if not count:
            why = " with the closures in place" if opens is not self._opens else ""
            raise NoRouteError(f"no route from {source} to {target} for {g.vclass}{why}.")
        ids = self._ids
        off = self._path_off
        return Route([ids[i] for i in self._ints[off : off + count].tolist()], cost, settled, self.metric, algo)

    def indices(
        self,
        s: int,
        t: int,
        algo: str = "astar",
        edge_open: np.ndarray | None = None,
        arc_open: np.ndarray | None = None,
    ) -> tuple[float, int, np.ndarray]:
        """The raw query on edge indices: (cost, settled, path indices); inf cost when unreachable."""
        mode = MODES[algo]
        if mode == 2 and not self.landmarks:
            self._pack(*self._landmarks(16, 0))
        opens = self._opens
        if edge_open is not None and arc_open is not None:
            opens = np.concatenate((edge_open, arc_open)).astype(np.uint8, copy=False)
        cost, settled, count = query(self._ints, self._floats, opens, int(s), int(t), mode)
        return cost, settled, self._ints[self._path_off : self._path_off + count].copy()

    def replan(self, current: str, target: str, closures: Closures, algo: str = "astar") -> Route:
        """Re-plan from the edge the vehicle is on: the current edge stays the first edge of the route.

        The vehicle cannot leave its edge, so only closures ahead of it matter: the current edge is
        kept open even if it is itself closed behind the vehicle.
        """
        edge_open, arc_open = closures.masks(self.graph)
        edge_open[self.graph.edge(current, "current edge")] = self.graph.usable[self.graph.index[current]]
        return self.route(current, target, algo, masks=(edge_open, arc_open))
