"""The compiled road graph: a SUMO network as flat CSR arrays over its edges, with junction costs.

Routing nodes are the normal edges of the network; an arc ``p -> q`` exists where a lane of ``p``
connects to a lane of ``q`` for the vehicle class (so turn restrictions hold). Costs follow the node
convention of SUMO's routers: a route costs the sum of its edges, first and last in full, plus the
cost of the junction-internal lanes between consecutive edges.

Junction models (``junctions=``):

- ``first``: SUMO's C++ router (``MSEdge::getViaSuccessors``): for a pair of edges the via lane of the
  *first* connection (lanes in index order, connections in file order, any vehicle class) is taken,
  not the cheapest (sumo#6078), and its chain of internal edges is followed through each internal
  edge's first lane; an internal edge costs its first lane's length (and speed).
- ``cheapest``: sumolib's ``getShortestPath`` (``Net.getInternalPath``): the cheapest chain of via
  lanes among the connections the class may use.
- ``none``: junctions are free (an edge-only model).

The default is ``first`` for ``time`` (the reference is ``libsumo.simulation.findRoute``) and
``cheapest`` for ``length`` (the reference is sumolib).
"""

from __future__ import annotations

import json
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from navtactic.errors import NavtacticError

METRICS = ("length", "time")
JUNCTION_MODELS = ("first", "cheapest", "none")
DEFAULT_JUNCTIONS = {"time": "first", "length": "cheapest"}
# maxSpeed of SUMO's default vehicle type for a class (m/s); a car's time on an edge is
# length / min(max speed, speed limit), as in MSEdge::getMinimumTravelTime.
CLASS_MAX_SPEED = {
    "passenger": 200 / 3.6,
    "truck": 130 / 3.6,
    "bus": 100 / 3.6,
    "bicycle": 20 / 3.6,
    "pedestrian": 5.4 / 3.6,
}


@dataclass
class RoadGraph:
    """A network's edge graph for one vehicle class, as flat arrays."""

    source: str
    vclass: str
    edge_ids: list[str]
    length: np.ndarray  # first lane's length (m), as SUMO's MSEdge
    speed: np.ndarray  # first lane's speed limit (m/s)
    usable: np.ndarray  # bool: some lane allows the class
    end_xy: np.ndarray  # (n, 2) end point of the edge shape, for the straight-line heuristic
    shapes: list[np.ndarray]  # edge shapes, for plots
    from_junction: np.ndarray
    to_junction: np.ndarray
    junction_ids: list[str]
    junction_xy: np.ndarray
    lane_ptr: np.ndarray  # lanes of edge i are lane_ptr[i]:lane_ptr[i+1]
    lane_allowed: np.ndarray  # bool per lane: the class may use it
    indptr: np.ndarray  # CSR over arcs
    head: np.ndarray
    via_length_first: np.ndarray
    via_time_first: np.ndarray
    via_length_cheapest: np.ndarray
    via_time_cheapest: np.ndarray
    conn_ptr: np.ndarray  # usable lane connections of arc k are conn_ptr[k]:conn_ptr[k+1]
    conn_from_lane: np.ndarray  # lane index within the from-edge
    conn_to_lane: np.ndarray  # lane index within the to-edge
    max_speed: float
    has_geo: bool = False
    index: dict[str, int] = field(default_factory=dict)
    internal_ids: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        if not self.index:
            self.index = {e: i for i, e in enumerate(self.edge_ids)}

    @property
    def n_edges(self) -> int:
        return len(self.edge_ids)

    @property
    def n_arcs(self) -> int:
        return int(self.head.shape[0])

    def tails(self) -> np.ndarray:
        return np.repeat(np.arange(self.n_edges, dtype=np.int32), np.diff(self.indptr)).astype(np.int32)

    def edge_cost(self, metric: str) -> np.ndarray:
        check_metric(metric)
        if metric == "length":
            return self.length.copy()
        return self.length / np.minimum(self.max_speed, self.speed)

    def arc_cost(self, metric: str, junctions: str | None = None) -> np.ndarray:
        """Cost of each arc p -> q: the junction between them plus the whole of q."""
        junctions = junctions or DEFAULT_JUNCTIONS[metric]
        if junctions not in JUNCTION_MODELS:
            raise NavtacticError(f"junction model must be one of {', '.join(JUNCTION_MODELS)}, not {junctions!r}.")
        via = {
            ("first", "length"): self.via_length_first,
            ("first", "time"): self.via_time_first,
            ("cheapest", "length"): self.via_length_cheapest,
            ("cheapest", "time"): self.via_time_cheapest,
        }.get((junctions, metric), np.zeros(self.n_arcs))
        return via + self.edge_cost(metric)[self.head]

    def edge(self, edge_id: str, role: str = "edge") -> int:
        """Index of a SUMO edge id; unknown ids get close matches suggested."""
        i = self.index.get(edge_id)
        if i is not None:
            return i
        if edge_id in self.internal_ids or edge_id.startswith(":"):
            raise NavtacticError(f"{role} {edge_id} is a junction-internal edge; give a normal edge id.")
        import difflib

        close = difflib.get_close_matches(edge_id, self.edge_ids, n=3, cutoff=0.6)
        hint = f"; did you mean {', '.join(close)}?" if close else "."
        raise NavtacticError(f"{role} {edge_id} is not an edge of {Path(self.source).name}{hint}")


def check_metric(metric: str) -> None:
    if metric not in METRICS:
        raise NavtacticError(f"metric must be length or time, not {metric!r}.")


def _chain_first(net, lane_id: str, max_speed: float) -> tuple[float, float]:
    """SUMO's via cost: follow internal edges through their first lane's first connection."""
    length = time = 0.0
    for _ in range(64):
        first = net.getLane(lane_id).getEdge().getLanes()[0]
        length += first.getLength()
        time += first.getLength() / min(max_speed, first.getSpeed())
        out = first.getOutgoing()
        lane_id = out[0].getViaLaneID() if out else ""
        if not lane_id:
            break
    return length, time


def _chain_lanes(net, lane_id: str, fastest: bool) -> float:
    """sumolib's via cost of one connection: its via lanes, each followed by its first connection."""
    cost = 0.0
    for _ in range(64):
        lane = net.getLane(lane_id)
        cost += lane.getLength() / lane.getSpeed() if fastest else lane.getLength()
        out = lane.getOutgoing()
        lane_id = out[0].getViaLaneID() if out else ""
        if not lane_id:
            break
    return cost


def compile_graph(net, source: str | Path, vclass: str = "passenger") -> RoadGraph:
    """Compile a sumolib network (read with internal lanes) into a RoadGraph for ``vclass``."""
    edges = [e for e in net.getEdges() if e.getFunction() == ""]
    index = {e.getID(): i for i, e in enumerate(edges)}
    n = len(edges)
    max_speed = CLASS_MAX_SPEED.get(vclass, 200 / 3.6)
    junctions = list(net.getNodes())
    jindex = {j.getID(): k for k, j in enumerate(junctions)}
    length = np.empty(n)
    speed = np.empty(n)
    usable = np.zeros(n, dtype=bool)
    end_xy = np.empty((n, 2))
    lane_ptr = np.zeros(n + 1, dtype=np.int32)
    lane_allowed: list[bool] = []
    shapes = []
    indptr = np.zeros(n + 1, dtype=np.int32)
    head: list[int] = []
    via_lf: list[float] = []
    via_tf: list[float] = []
    via_lc: list[float] = []
    via_tc: list[float] = []
    conn_ptr = [0]
    conn_from: list[int] = []
    conn_to: list[int] = []
    for i, e in enumerate(edges):
        lanes = e.getLanes()
        length[i] = lanes[0].getLength()
        speed[i] = lanes[0].getSpeed()
        allowed = [ln.allows(vclass) for ln in lanes]
        lane_allowed.extend(allowed)
        lane_ptr[i + 1] = lane_ptr[i] + len(lanes)
        usable[i] = any(allowed)
        shape = np.asarray(e.getShape(), dtype=float)[:, :2]
        shapes.append(shape)
        end_xy[i] = shape[-1]
        # successors in SUMO's order: lanes by index, each lane's connections in file order
        order: dict[int, list] = {}
        for lane in lanes:
            for c in lane.getOutgoing():
                j = index.get(c.getTo().getID())
                if j is not None:
                    order.setdefault(j, []).append(c)
        if usable[i]:
            for j, conns in order.items():
                ok = [
                    c
                    for c in conns
                    if c.getFromLane().allows(vclass) and c.getToLane().allows(vclass) and c.allows(vclass)
                ]
                if not ok:
                    continue
                via = conns[0].getViaLaneID()
                lf, tf = _chain_first(net, via, max_speed) if via else (0.0, 0.0)
                costs_l = [_chain_lanes(net, c.getViaLaneID(), False) for c in ok if c.getViaLaneID()]
                costs_t = [_chain_lanes(net, c.getViaLaneID(), True) for c in ok if c.getViaLaneID()]
                head.append(j)
                via_lf.append(lf)
                via_tf.append(tf)
                via_lc.append(min(costs_l) if costs_l else 0.0)
                via_tc.append(min(costs_t) if costs_t else 0.0)
                for c in ok:
                    conn_from.append(c.getFromLane().getIndex())
                    conn_to.append(c.getToLane().getIndex())
                conn_ptr.append(len(conn_from))
        indptr[i + 1] = len(head)
    internal = frozenset(e.getID() for e in net.getEdges() if e.getFunction() != "")
    return RoadGraph(
        source=str(source),
        vclass=vclass,
        edge_ids=[e.getID() for e in edges],
        length=length,
        speed=speed,
        usable=usable,
        end_xy=end_xy,
        shapes=shapes,
        from_junction=np.array([jindex[e.getFromNode().getID()] for e in edges], dtype=np.int32),
        to_junction=np.array([jindex[e.getToNode().getID()] for e in edges], dtype=np.int32),
        junction_ids=[j.getID() for j in junctions],
        junction_xy=np.array([j.getCoord()[:2] for j in junctions], dtype=float).reshape(-1, 2),
        lane_ptr=lane_ptr,
        lane_allowed=np.array(lane_allowed, dtype=bool),
        indptr=indptr,
        head=np.array(head, dtype=np.int32),
        via_length_first=np.array(via_lf),
        via_time_first=np.array(via_tf),
        via_length_cheapest=np.array(via_lc),
        via_time_cheapest=np.array(via_tc),
        conn_ptr=np.array(conn_ptr, dtype=np.int32),
        conn_from_lane=np.array(conn_from, dtype=np.int32),
        conn_to_lane=np.array(conn_to, dtype=np.int32),
        max_speed=max_speed,
        has_geo=bool(net.hasGeoProj()),
        index=index,
        internal_ids=internal,
    )


# Compiled graphs of known networks are cached as .npz files of plain arrays (no pickled objects) in
# the network cache's graphs/ folder, keyed by the SHA-256 of the network file and the vehicle class. A graph holds
# the via costs of every junction model, so one file serves all of them. Bump the version when the
# compiled arrays change meaning.
GRAPH_CACHE_VERSION = 1
_ARRAYS = (
    "length", "speed", "usable", "end_xy", "from_junction", "to_junction", "junction_xy", "lane_ptr",
    "lane_allowed", "indptr", "head", "via_length_first", "via_time_first", "via_length_cheapest",
    "via_time_cheapest", "conn_ptr", "conn_from_lane", "conn_to_lane",
)  # fmt: skip


def file_digest(path: Path) -> str:
    """SHA-256 of a file's bytes (a changed network gets a new cache entry)."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 22), b""):
            h.update(block)
    return h.hexdigest()


def _strings_to_arrays(items: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Strings as one UTF-8 byte array and offsets (XML ids cannot contain NUL, so no escaping)."""
    encoded = [x.encode("utf-8") for x in items]
    ptr = np.zeros(len(encoded) + 1, dtype=np.int64)
    np.cumsum([len(b) for b in encoded], out=ptr[1:])
    return np.frombuffer(b"".join(encoded), dtype=np.uint8), ptr


def _arrays_to_strings(blob: np.ndarray, ptr: np.ndarray) -> list[str]:
    data = blob.tobytes()
    bounds = ptr.tolist()
    return [data[a:b].decode("utf-8") for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def save_graph(graph: RoadGraph, path: Path, digest: str) -> None:
    """Write a graph as an .npz of plain arrays, atomically."""
    from navtactic.artifacts import atomic_write

    arrays = {name: getattr(graph, name) for name in _ARRAYS}
    for name in ("edge_ids", "junction_ids", "internal_ids"):
        arrays[f"{name}_blob"], arrays[f"{name}_ptr"] = _strings_to_arrays(
            sorted(graph.internal_ids) if name == "internal_ids" else getattr(graph, name)
        )
    arrays["shape_xy"] = np.concatenate(graph.shapes) if graph.shapes else np.zeros((0, 2))
    arrays["shape_ptr"] = np.concatenate(([0], np.cumsum([len(x) for x in graph.shapes]))).astype(np.int64)
    meta = {"version": GRAPH_CACHE_VERSION, "digest": digest, "vclass": graph.vclass}
    arrays["meta"] = np.array(json.dumps(meta))
    arrays["scalars"] = np.array([graph.max_speed, float(graph.has_geo)])

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    atomic_write(path, write)


def read_cached_graph(path: Path, source: Path, digest: str, vclass: str) -> RoadGraph | None:
    """The cached graph, or None when the file is missing, unreadable or for another network version."""
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta != {"version": GRAPH_CACHE_VERSION, "digest": digest, "vclass": vclass}:
                return None
            arrays = {name: z[name] for name in _ARRAYS}
            ids = {
                name: _arrays_to_strings(z[f"{name}_blob"], z[f"{name}_ptr"])
                for name in ("edge_ids", "junction_ids", "internal_ids")
            }
            shape_xy, shape_ptr = z["shape_xy"], z["shape_ptr"]
            max_speed, has_geo = (float(x) for x in z["scalars"])
    except (OSError, KeyError, ValueError, EOFError, zlib.error, zipfile.BadZipFile, UnicodeDecodeError):
        return None
    if len(shape_ptr) != len(ids["edge_ids"]) + 1 or len(arrays["indptr"]) != len(ids["edge_ids"]) + 1:
        return None
    return RoadGraph(
        source=str(source),
        vclass=vclass,
        edge_ids=ids["edge_ids"],
        shapes=np.split(shape_xy, shape_ptr[1:-1]),
        junction_ids=ids["junction_ids"],
        max_speed=max_speed,
        has_geo=bool(has_geo),
        internal_ids=frozenset(ids["internal_ids"]),
        **arrays,
    )


def graph_cache_path(source: Path, digest: str, vclass: str) -> Path:
    from navtactic.nav.networks import cache_dir

    stem = source.name.split(".")[0]
    return cache_dir() / "graphs" / f"{stem}-{digest[:20]}-{vclass}.npz"


def load_graph(spec: str | Path, vclass: str = "passenger", cache: bool | None = None) -> RoadGraph:
    """Resolve a network (path or short name), read it once with sumolib and compile it.

    ``cache`` (default: on for known networks, i.e. the wheel's and generated ones, off for other
    files) keeps the compiled arrays in the network cache's ``graphs/`` folder
    (:func:`~navtactic.nav.networks.cache_dir`) so that the next load skips sumolib;
    the entry is keyed by the file's SHA-256, so an edited network is compiled afresh.
    """
    from navtactic.nav.networks import is_known_network, read_sumolib_net, resolve_network

    path = resolve_network(spec)
    try:
        import sumolib

        known = set(sumolib.net.lane.SUMO_VEHICLE_CLASSES)
    except (ImportError, AttributeError):
        known = set()
    if known and vclass not in known:
        raise NavtacticError(f"vehicle class {vclass!r} is not a SUMO class (e.g. passenger, truck, bus).")
    if cache is None:
        cache = is_known_network(path)
    if cache:
        digest = file_digest(path)
        entry = graph_cache_path(path, digest, vclass)
        graph = read_cached_graph(entry, path, digest, vclass) if entry.exists() else None
        if graph is not None:
            return graph
    graph = compile_graph(read_sumolib_net(path), path, vclass)
    if cache:
        try:
            save_graph(graph, entry, digest)
        except OSError:
            pass  # a read-only cache only costs the next load its time
    return graph
