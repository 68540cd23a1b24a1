"""The road as the kernels see it: the lane tables read from a highway-env network, and the geometry of its
straight lanes along x (the closest lane, ``on_lane``, distances along a lane, which lanes are
reachable, ``follow_road`` onto the next road's lane)."""

from __future__ import annotations

import numpy as np

from navtactic.errors import NavtacticError
from navtactic.highway.sim.exact import wrap_to_pi
from navtactic.highway.sim.layout import (
    L_COUNT,
    L_FIRST,
    L_FORBIDDEN,
    L_INDEX,
    L_LENGTH,
    L_LIMIT,
    L_NEXT,
    L_SEARCH_NEXT,
    L_SEARCH_PREV,
    L_SEGMENT,
    L_WIDTH,
    L_X,
    L_Y,
    LANE,
    NLF,
    NLI,
    ROAD_END_REFUSED,
    ROAD_ENDS,
    TARGET_LANE,
    VEHICLE_LENGTH,
    X,
    Y,
    inline,
    jit,
)


@inline
def closest_lane(x: float, y: float, heading: float, lt) -> int:
    """RoadNetwork.get_closest_lane_index: the first lane (in the network's order) of least
    distance_with_heading; every lane is straight along x (heading 0)."""
    best, best_d = 0, np.inf
    angle = abs(wrap_to_pi(heading - 0.0))
    for q in range(lt.shape[0]):
        s = x - lt[q, L_X]
        r = y - lt[q, L_Y]
        d = abs(r) + max(s - lt[q, L_LENGTH], 0.0) + max(0.0 - s, 0.0) + 1.0 * angle
        if d < best_d:
            best, best_d = q, d
    return best


@inline
def on_lane(f, b, v, lt, q, margin) -> tuple[bool, float]:
    """StraightLane.on_lane(vehicle v's position, margin) and v's longitudinal coordinate on lane q."""
    s_v = f[b, v, X] - lt[q, L_X]
    lat_v = f[b, v, Y] - lt[q, L_Y]
    return (
        abs(lat_v) <= lt[q, L_WIDTH] / 2 + margin and -VEHICLE_LENGTH <= s_v < lt[q, L_LENGTH] + VEHICLE_LENGTH
    ), s_v


@inline
def lane_distance(f, k, b, i, v, lt) -> float:
    """Vehicle.lane_distance_to: v's longitudinal coordinate less i's, both on i's lane."""
    x0 = lt[k[b, i, LANE], L_X]
    return (f[b, v, X] - x0) - (f[b, i, X] - x0)


@inline
def reachable(f, b, i, lane, lt, li) -> bool:
    """StraightLane.is_reachable_from(vehicle i's position): never for a forbidden lane."""
    if li[lane, L_FORBIDDEN]:
        return False
    s, lat = f[b, i, X] - lt[lane, L_X], f[b, i, Y] - lt[lane, L_Y]
    return abs(lat) <= 2 * lt[lane, L_WIDTH] and 0 <= s < lt[lane, L_LENGTH] + VEHICLE_LENGTH


@jit
def _next_lane(f, k, b, i, lt, li, errors, closest):
    """RoadNetwork.next_lane from vehicle i's target lane, which it has come to the end of: on the next
    road (the road's one successor, which every route here follows) the same index if that road has as
    many lanes (unless ``closest``: CorridorVehicle.follow_road of a car that keeps to its route's lanes),
    else the first of its lanes closest to the vehicle's position projected on the lane's centre (none:
    the error flag, or the lane stays the target)."""
    target = k[b, i, TARGET_LANE]
    first = li[target, L_NEXT]
    if first == ROAD_END_REFUSED:
        errors[b] |= ROAD_ENDS
        return
    if first < 0:
        return
    count = li[first, L_COUNT]
    if count == li[target, L_COUNT] and not closest:
        k[b, i, TARGET_LANE] = first + li[target, L_INDEX]
        return
    s = f[b, i, X] - lt[target, L_X]
    px = (lt[target, L_X] + s * 1.0) + 0.0 * -0.0  # lane.position(long, 0)
    py = (lt[target, L_Y] + s * 0.0) + 0.0 * 1.0
    best, best_d = first, np.inf
    for q in range(first, first + count):
        sq, rq = px - lt[q, L_X], py - lt[q, L_Y]
        d = abs(rq) + max(sq - lt[q, L_LENGTH], 0.0) + max(0.0 - sq, 0.0)  # StraightLane.distance
        if d < best_d:
            best, best_d = q, d
    k[b, i, TARGET_LANE] = best


@inline
def follow_road(f, k, b, i, lt, li, errors, closest) -> None:
    """ControlledVehicle.follow_road: past the end of its target lane (StraightLane.after_end) a vehicle
    targets the next lane."""
    target = k[b, i, TARGET_LANE]
    if f[b, i, X] - lt[target, L_X] > lt[target, L_LENGTH] - VEHICLE_LENGTH / 2:
        _next_lane(f, k, b, i, lt, li, errors, closest)


def lane_tables(network, connected: bool, road_end: int) -> tuple[np.ndarray, np.ndarray, dict]:
    """The float and integer lane tables (columns ``L_*``) of a highway-env road network whose roads are
    straight lanes along x laid one after the other (each road's one successor is the next road), read
    from its own lanes so that every figure is highway-env's; and each lane index's row. ``connected``:
    the neighbour search adds the connected lanes (``neighbour_vehicles_connected_lanes``); ``road_end``:
    :data:`ROAD_END_STAYS` or :data:`ROAD_END_REFUSED` for the lanes of the last road."""
    from highway_env.road.lane import StraightLane

    roads = [(_from, _to) for _from, to in network.graph.items() for _to in to]
    rows: dict = {}
    first: dict = {}
    for _from, _to in roads:
        first[(_from, _to)] = len(rows)
        for i, lane in enumerate(network.graph[_from][_to]):
            if (
                not isinstance(lane, StraightLane)
                or lane.direction[0] != 1.0
                or lane.direction[1] != 0.0
                or lane.direction_lateral[0] != 0.0
                or lane.direction_lateral[1] != 1.0
            ):
                raise NavtacticError("the batched simulator models straight lanes along x only.")
            rows[(_from, _to, i)] = len(rows)
    lt = np.zeros((len(rows), NLF))
    li = np.zeros((len(rows), NLI), dtype=np.int64)
    for r, (_from, _to) in enumerate(roads):
        lanes = network.graph[_from][_to]
        successors = list(network.graph.get(_to, {}))
        if len(successors) > 1:
            raise NavtacticError("the batched simulator models roads with one successor each.")
        predecessors = [(f_, _from) for f_, to in network.graph.items() if _from in to]
        for i, lane in enumerate(lanes):
            q = rows[(_from, _to, i)]
            limit = np.nan if lane.speed_limit is None else lane.speed_limit
            lt[q] = (lane.start[1], lane.start[0], lane.length, limit, lane.width, getattr(lane, "ends_at", np.inf))
            li[q, L_SEGMENT], li[q, L_INDEX], li[q, L_FIRST], li[q, L_COUNT] = r, i, first[(_from, _to)], len(lanes)
            li[q, L_FORBIDDEN] = bool(lane.forbidden)
            li[q, L_NEXT] = first[(_to, successors[0])] if successors else road_end
            li[q, L_SEARCH_NEXT] = li[q, L_SEARCH_PREV] = -1
            if connected:
                for road in [(_to, t) for t in successors]:
                    n = len(network.graph[road[0]][road[1]])
                    if n:
                        li[q, L_SEARCH_NEXT] = first[road] + (i if i < n else 0)
                for road in predecessors:
                    n = len(network.graph[road[0]][road[1]])
                    if n:
                        li[q, L_SEARCH_PREV] = first[road] + (i if i < n else 0)
                if len(predecessors) > 1:
                    raise NavtacticError("the batched simulator models roads with one predecessor each.")
    if np.isnan(lt[:, L_LIMIT]).any():
        raise NavtacticError("the batched simulator models lanes with speed limits only.")
    return lt, li, rows
