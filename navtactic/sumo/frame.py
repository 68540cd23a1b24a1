"""The corridor's frame on SUMO's roads: where a SUMO vehicle stands in the corridor a policy was trained on, and
where the corridor's ego stands in SUMO.

The corridor (:mod:`navtactic.highway.corridor`) lays a route's edges end to end along x, each lane 4 m wide,
the lanes that continue lined up. SUMO's roads curve, their lanes are 3-3.75 m wide, and between two edges the
car crosses a junction on an internal lane. :class:`RouteFrame` maps one onto the other, curvilinearly:

- x is the distance along the route: on route edge k at lane position p, ``starts[k] + p`` (p scaled to the
  edge's length where a lane is longer or shorter than the edge); on the internal lanes from edge k to edge
  k + 1, ``starts[k] + length[k]`` plus the share of the junction crossed times the junction's length (the
  internal lanes of the first pair of lanes that continue, as the corridor lines its lanes up by that pair).
  The corridor's segment k is therefore edge k and the junction after it (:meth:`segments`).
- y is the corridor's lane centre (``offsets[k] + lane * width``, the lanes counted from the left) less
  SUMO's lateral offset in the lane (positive to the left) scaled to the corridor's lane width; on a
  junction the centre moves linearly from the lane it leaves to the lane it reaches.
- heading is the angle to the lane's direction where the vehicle is, positive to the right (highway-env's
  sense: y grows to the right).

A vehicle on an edge or junction lane off the route is not in the frame (the corridor has no cross traffic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from navtactic.errors import NavtacticError
from navtactic.nav.corridor import Segment


@dataclass
class Path:
    """A lane (or a chain of internal lanes) as a polyline, with SUMO's lane length of each piece."""

    lanes: list[str]
    points: np.ndarray
    """(n, 2) [m] the pieces' shapes end to end."""
    starts: np.ndarray = field(init=False)
    """SUMO's position [m] at which each piece starts, along the whole path."""
    geo: np.ndarray = field(init=False)
    """Cumulative geometric length [m] at each point."""
    length: float = field(init=False)
    """SUMO's length [m] of the whole path."""
    scale: float = field(init=False)
    """Geometric length per metre of SUMO's length (a lane's length may be set apart from its shape)."""

    @classmethod
    def of(cls, ls, lanes: list[str]) -> Path:
        pts: list[np.ndarray] = []
        starts: list[float] = []
        at = 0.0
        for lane in lanes:
            shape = np.asarray(ls.lane.getShape(lane), dtype=np.float64)[:, :2]
            if pts and np.allclose(pts[-1][-1], shape[0]):
                shape = shape[1:]
            pts.append(shape)
            starts.append(at)
            at += float(ls.lane.getLength(lane))
        path = cls(list(lanes), np.concatenate(pts))
        path.starts = np.asarray(starts)
        d = np.hypot(*np.diff(path.points, axis=0).T)
        path.geo = np.concatenate([[0.0], np.cumsum(d)])
        path.length = at
        path.scale = float(path.geo[-1]) / at if at > 0 else 1.0
        return path

    def locate(self, lane: str, pos: float) -> float:
        """The position along the whole path of position ``pos`` on its piece ``lane``."""
        return float(self.starts[self.lanes.index(lane)]) + pos

    def piece(self, s: float) -> tuple[str, float]:
        """The piece at path position ``s`` and the position on it."""
        k = max(int(np.searchsorted(self.starts, s, side="right")) - 1, 0)
        return self.lanes[k], s - float(self.starts[k])

    def point(self, s: float) -> tuple[float, float, float]:
        """(x, y, direction) at path position ``s``: SUMO's coordinates [m] and the direction of travel [rad,
        counter-clockwise from east]."""
        g = min(max(s * self.scale, 0.0), float(self.geo[-1]))
        k = min(max(int(np.searchsorted(self.geo, g, side="right")) - 1, 0), len(self.points) - 2)
        a, b = self.points[k], self.points[k + 1]
        span = float(self.geo[k + 1] - self.geo[k])
        t = (g - float(self.geo[k])) / span if span > 0 else 0.0
        x, y = a + t * (b - a)
        return float(x), float(y), math.atan2(float(b[1] - a[1]), float(b[0] - a[0]))


def wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


@dataclass
class Pose:
    """Where the ego stands in SUMO: the lane (edge id and index, for ``moveToXY``), its position, the point and
    SUMO's angle (degrees, clockwise from north)."""

    lane: str
    pos: float
    x: float
    y: float
    angle: float

    @property
    def edge(self) -> str:
        return self.lane.rsplit("_", 1)[0]

    @property
    def index(self) -> int:
        return int(self.lane.rsplit("_", 1)[1])


class RouteFrame:
    """The route's corridor frame in a running SUMO (``ls``: libsumo, started on the route's network).

    ``segments`` are the route's corridor segments (:func:`navtactic.nav.corridor.corridor`) and ``sumo_lanes``
    each edge's SUMO lane indices in the corridor's lane order (:func:`navtactic.nav.corridor.usable_lanes`).
    The corridor's lateral layout (``offsets``, ``width``) is set by :meth:`place`, from the corridor
    environment built on :meth:`segments`, so that both read it from one place."""

    def __init__(self, ls, segments: list[Segment], sumo_lanes: list[list[int]]) -> None:
        self.segments_in = segments
        self.lanes: list[list[Path]] = []
        self.widths: list[list[float]] = []
        self.where: dict[str, tuple] = {}
        for k, (seg, order) in enumerate(zip(segments, sumo_lanes, strict=True)):
            paths = [Path.of(ls, [f"{seg.edge}_{sumo}"]) for sumo in order]
            self.lanes.append(paths)
            self.widths.append([float(ls.lane.getWidth(p.lanes[0])) for p in paths])
            for i, p in enumerate(paths):
                self.where[p.lanes[0]] = ("edge", k, i)
        self.chains: list[dict[tuple[int, int], Path]] = []
        self.junction: list[float] = []
        for k, seg in enumerate(segments):
            chains: dict[tuple[int, int], Path] = {}
            if k + 1 < len(segments):
                for i, to in seg.continues.items():
                    for j in to:
                        lanes = _internal(ls, self.lanes[k][i].lanes[0], self.lanes[k + 1][j].lanes[0])
                        if lanes:
                            chains[(i, j)] = Path.of(ls, lanes)
                            for lane in lanes:
                                self.where.setdefault(lane, ("junction", k, i, j))
            self.chains.append(chains)
            first = min(seg.continues.items())[0] if seg.continues else 0
            pair = (first, min(seg.continues[first])) if seg.continues.get(first) else None
            self.junction.append(chains[pair].length if pair in chains else 0.0)
        self.length = [s.length for s in segments]
        self.starts = np.concatenate(
            [[0.0], np.cumsum([a + b for a, b in zip(self.length, self.junction, strict=True)])]
        )[:-1]
        self.offsets: list[float] = []
        self.width = 4.0

    def paths(self) -> list[Path]:
        """Every lane and junction chain of the frame."""
        return [p for lanes in self.lanes for p in lanes] + [p for chains in self.chains for p in chains.values()]

    def segments(self) -> list[dict]:
        """The corridor's segments of this frame: each route edge with the junction after it."""
        return [
            {**s.to_dict(), "length": round(s.length + j, 6)}
            for s, j in zip(self.segments_in, self.junction, strict=True)
        ]

    def place(self, offsets: list[float], width: float) -> None:
        self.offsets, self.width = [float(o) for o in offsets], float(width)

    def centre(self, k: int, i: int) -> float:
        return self.offsets[k] + i * self.width

    # -- SUMO to the corridor ---------------------------------------------------------------------
    def to_corridor(self, lane: str, pos: float, lat: float, angle: float) -> tuple[float, float, float] | None:
        """(x, y, heading) in the corridor of a vehicle on SUMO lane ``lane`` at position ``pos`` [m], lateral
        offset ``lat`` [m, positive to the left] and SUMO angle ``angle`` [degrees, clockwise from north];
        None off the route."""
        found = self.where.get(lane)
        if found is None:
            return None
        direction = math.radians(90.0 - angle)
        if found[0] == "edge":
            _, k, i = found
            path = self.lanes[k][i]
            x = float(self.starts[k]) + pos * (self.length[k] / path.length if path.length > 0 else 1.0)
            y = self.centre(k, i) - lat * self.width / self.widths[k][i]
            return x, y, wrap(path.point(pos)[2] - direction)
        _, k, i, j = found
        path = self.chains[k][(i, j)]
        s = path.locate(lane, pos)
        f = min(max(s / path.length, 0.0), 1.0) if path.length > 0 else 1.0
        x = float(self.starts[k]) + self.length[k] + f * self.junction[k]
        width = (1 - f) * self.widths[k][i] + f * self.widths[k + 1][j]
        y = (1 - f) * self.centre(k, i) + f * self.centre(k + 1, j) - lat * self.width / width
        return x, y, wrap(path.point(s)[2] - direction)

    # -- the corridor to SUMO ---------------------------------------------------------------------
    def segment_at(self, x: float) -> int:
        return min(max(int(np.searchsorted(self.starts, x, side="right")) - 1, 0), len(self.starts) - 1)

    def nearest_lane(self, k: int, y: float) -> int:
        return min(max(round((y - self.offsets[k]) / self.width), 0), len(self.lanes[k]) - 1)

    def to_sumo(self, x: float, y: float, heading: float, lane: int) -> Pose | None:
        """Where SUMO must put the ego that stands at (x, y, heading) in the corridor; ``lane`` is the corridor
        lane it is in (highway-env's lane index), which decides the junction lanes it crosses after an edge.
        None where the frame has no lane: past a junction the ego's lane does not cross."""
        k = self.segment_at(x)
        u = x - float(self.starts[k])
        if u <= self.length[k] or self.junction[k] <= 0:
            i = self.nearest_lane(k, y)
            path = self.lanes[k][i]
            s = min(u, self.length[k]) * (path.length / self.length[k] if self.length[k] > 0 else 1.0)
            lat = (self.centre(k, i) - y) * self.widths[k][i] / self.width
        else:
            f = min((u - self.length[k]) / self.junction[k], 1.0)
            i = min(max(lane, 0), len(self.lanes[k]) - 1)
            to = [j for (a, j) in self.chains[k] if a == i]
            if not to:
                return None

            def centre(j: int) -> float:
                return (1 - f) * self.centre(k, i) + f * self.centre(k + 1, j)

            j = min(to, key=lambda j: (abs(y - centre(j)), j))
            path = self.chains[k][(i, j)]
            s = f * path.length
            width = (1 - f) * self.widths[k][i] + f * self.widths[k + 1][j]
            lat = (centre(j) - y) * width / self.width
        px, py, direction = path.point(s)
        piece, pos = path.piece(s)
        angle = direction - heading
        return Pose(
            piece,
            pos,
            px - math.sin(direction) * lat,
            py + math.cos(direction) * lat,
            (90.0 - math.degrees(angle)) % 360.0,
        )


def _internal(ls, start: str, goal: str) -> list[str]:
    """The internal lanes SUMO drives from lane ``start`` to lane ``goal`` (empty when they are joined directly
    or not at all)."""
    for link in ls.lane.getLinks(start):
        if link[0] != goal:
            continue
        chain: list[str] = []
        lane = link[4]
        while lane and lane.startswith(":") and len(chain) < 8:
            chain.append(lane)
            nxt = [ln[4] or ln[0] for ln in ls.lane.getLinks(lane)]
            lane = next((n for n in nxt if n == goal or n.startswith(":")), "")
            if lane == goal:
                break
        return chain
    raise NavtacticError(f"SUMO has no connection from lane {start} to lane {goal}.")
