"""The corridor a navigation route lays down for the tactical level: one segment per route edge.

A :class:`Segment` is what the tactical level needs of a route edge, in plain numbers: its length and
speed limit, its lanes for the vehicle class, and which of them continue onto the next route edge
(from SUMO's lane connections) and onto which lanes there. Lanes are numbered as highway-env numbers
them, from the left (SUMO's lane 0 is the rightmost: the order is reversed), and only the lanes the
class may use count (a sidewalk or a bus lane is not a lane of the corridor).

:func:`corridor` builds the segments of a route on a compiled :class:`~navtactic.nav.graph.RoadGraph`;
a route edge without a usable lane, two route edges that are not connected, or an edge none of whose
lanes continue onto the next one is refused in one sentence.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from navtactic.errors import NavtacticError
from navtactic.nav.graph import RoadGraph


@dataclass(frozen=True)
class Segment:
    """A route edge as the tactical level sees it."""

    edge: str
    length: float
    """[m], the edge's first lane (as SUMO's MSEdge)."""
    speed_limit: float
    """[m/s]"""
    lanes: int
    """Lanes the vehicle class may use, numbered 0 (leftmost) .. lanes - 1 (rightmost)."""
    continues: dict[int, tuple[int, ...]]
    """Lane -> the next segment's lanes it connects to; a lane missing here ends with the edge (a
    lane drop, or a lane that turns elsewhere). The last segment's lanes all continue (to nothing)."""

    def to_dict(self) -> dict:
        out = asdict(self)
        out["continues"] = {str(k): list(v) for k, v in self.continues.items()}
        return out


def usable_lanes(graph: RoadGraph, i: int) -> list[int]:
    """SUMO lane indices of edge ``i`` the class may use, leftmost first (highway-env's order): the corridor's
    lane ``k`` of the edge is SUMO's lane ``usable_lanes(graph, i)[k]``."""
    start, stop = int(graph.lane_ptr[i]), int(graph.lane_ptr[i + 1])
    allowed = [k for k in range(stop - start) if graph.lane_allowed[start + k]]
    return sorted(allowed, reverse=True)


def corridor(graph: RoadGraph, edges: list[str]) -> list[Segment]:
    """The segments of the route ``edges`` (SUMO edge ids in driving order) on ``graph``."""
    if not edges:
        raise NavtacticError("a corridor needs a route of at least one edge.")
    idx = [graph.edge(e, "route edge") for e in edges]
    order = []
    for e, i in zip(edges, idx, strict=True):
        lanes = usable_lanes(graph, i)
        if not lanes:
            raise NavtacticError(f"route edge {e} has no lane that vehicle class {graph.vclass} may use.")
        order.append(lanes)
    segments = []
    for k, (e, i) in enumerate(zip(edges, idx, strict=True)):
        ours = {sumo: hw for hw, sumo in enumerate(order[k])}
        if k + 1 == len(edges):
            continues: dict[int, tuple[int, ...]] = {hw: () for hw in range(len(order[k]))}
        else:
            j = idx[k + 1]
            arcs = [a for a in range(int(graph.indptr[i]), int(graph.indptr[i + 1])) if int(graph.head[a]) == j]
            if not arcs:
                raise NavtacticError(
                    f"route edges {e} and {edges[k + 1]} are not connected for vehicle class {graph.vclass}."
                )
            theirs = {sumo: hw for hw, sumo in enumerate(order[k + 1])}
            links: dict[int, set[int]] = {}
            a = arcs[0]
            for c in range(int(graph.conn_ptr[a]), int(graph.conn_ptr[a + 1])):
                src, dst = int(graph.conn_from_lane[c]), int(graph.conn_to_lane[c])
                if src in ours and dst in theirs:
                    links.setdefault(ours[src], set()).add(theirs[dst])
            if not links:
                raise NavtacticError(f"no lane of route edge {e} continues onto {edges[k + 1]}.")
            continues = {hw: tuple(sorted(to)) for hw, to in sorted(links.items())}
        segments.append(
            Segment(
                edge=e,
                length=float(graph.length[i]),
                speed_limit=float(graph.speed[i]),
                lanes=len(order[k]),
                continues=continues,
            )
        )
    return segments
