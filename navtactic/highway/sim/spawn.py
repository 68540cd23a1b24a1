"""Initial states: the vehicles of a road drawn as highway-env draws them (``Vehicle.create_random``,
``IDMVehicle.randomize_behavior``, with navtactic's traffic behind the ego; the corridor's
``CorridorEnv._make_vehicles``), draw for draw from the road's random stream."""

from __future__ import annotations

import numpy as np

from navtactic.highway.sim.layout import (
    CHECKS,
    COMPLETED,
    CORRIDOR_MIN_SPEED,
    DELTA,
    DELTA_HIGH,
    DELTA_LOW,
    EGO,
    HEADING,
    IDM,
    KIND,
    L_INDEX,
    L_LIMIT,
    L_SEGMENT,
    L_X,
    L_Y,
    LANE,
    LANE_CHANGE_DELAY,
    LAST_LANE,
    MAX_SPEED,
    MIN_SPEED,
    MISSED,
    OBSTACLE,
    PI,
    SEGMENT,
    SPEED,
    TARGET_LANE,
    TARGET_SPEED,
    TIMER,
    VMAX,
    VMIN,
    X,
    Y,
    jit,
)
from navtactic.highway.sim.road import closest_lane
from navtactic.highway.sim.streams import integers, uniform


@jit
def _create(
    f, k, words, pos, has32, u32, b, i, errors, kind, speed, lane_id, spacing, lt, exp_lanes, checks, vmin, vmax
):
    """Vehicle.create_random as vehicle i on the one road of a one-segment network (its _from and _to
    draws take no numbers: one node each)."""
    lanes = lt.shape[0]
    lane = lane_id if lane_id >= 0 else integers(words, pos, has32, u32, b, errors, lanes)
    limit = lt[lane, L_LIMIT]
    if speed < 0:
        speed = uniform(words, pos, b, errors, 0.7 * limit, 0.8 * limit)
    default_spacing = 12 + 1.0 * speed
    offset = spacing * default_spacing * exp_lanes
    if i > 0:
        x0 = f[b, 0, X] - lt[lane, L_X]
        for v in range(1, i):
            if f[b, v, X] - lt[lane, L_X] > x0:
                x0 = f[b, v, X] - lt[lane, L_X]
    else:
        x0 = 3 * offset
    x0 += offset * uniform(words, pos, b, errors, 0.9, 1.1)
    x = (lt[lane, L_X] + x0 * 1.0) + 0.0 * -0.0
    y = (lt[lane, L_Y] + x0 * 0.0) + 0.0 * 1.0
    f[b, i, X], f[b, i, Y], f[b, i, SPEED] = x, y, speed
    k[b, i, LANE] = k[b, i, TARGET_LANE] = closest_lane(x, y, 0.0, lt)
    k[b, i, KIND] = kind
    k[b, i, CHECKS] = checks
    f[b, i, VMIN], f[b, i, VMAX] = vmin, vmax
    if kind == IDM:
        f[b, i, TARGET_SPEED] = speed
        f[b, i, TIMER] = ((x0 + y) * PI) % LANE_CHANGE_DELAY
        f[b, i, DELTA] = uniform(words, pos, b, errors, DELTA_LOW, DELTA_HIGH)  # randomize_behavior


@jit
def draw_vehicles(
    f,
    k,
    count,
    ego,
    words,
    pos,
    has32,
    u32,
    envs,
    lt,
    vehicles_count,
    behind,
    spacing,
    ego_spacing,
    initial_lane,
    exp_lanes,
    traffic_checks,
    ego_vmin,
    ego_vmax,
    errors,
) -> None:
    for b in envs:
        f[b] = 0.0
        k[b] = 0
        errors[b] = 0
        i = 0
        for _ in range(behind):
            _create(
                f,
                k,
                words,
                pos,
                has32,
                u32,
                b,
                i,
                errors,
                IDM,
                -1.0,
                -1,
                spacing,
                lt,
                exp_lanes,
                traffic_checks,
                MIN_SPEED,
                MAX_SPEED,
            )
            i += 1
        _create(
            f,
            k,
            words,
            pos,
            has32,
            u32,
            b,
            i,
            errors,
            EGO,
            25.0,
            initial_lane,
            ego_spacing,
            lt,
            exp_lanes,
            1,
            ego_vmin,
            ego_vmax,
        )
        ego[b] = i
        i += 1
        for _ in range(vehicles_count - behind):
            _create(
                f,
                k,
                words,
                pos,
                has32,
                u32,
                b,
                i,
                errors,
                IDM,
                -1.0,
                -1,
                spacing,
                lt,
                exp_lanes,
                traffic_checks,
                MIN_SPEED,
                MAX_SPEED,
            )
            i += 1
        count[b] = i


@jit
def _lane_at(words, pos, has32, u32, b, errors, starts, ends, first, lanes, s, lane_id):
    """CorridorEnv._lane_at: the lane (a random one when ``lane_id`` < 0) of the segment at corridor
    position s, and the position along it."""
    segment = min(np.searchsorted(ends, s, side="right"), ends.size - 1)
    count = lanes[segment]
    index = integers(words, pos, has32, u32, b, errors, count) if lane_id < 0 else min(lane_id, count - 1)
    return first[segment] + index, s - starts[segment]


@jit
def _place(f, k, b, i, lt, lane, along):
    """A vehicle at lane.position(along, 0) with the lane's heading (0), on its closest lane."""
    x = (lt[lane, L_X] + along * 1.0) + 0.0 * -0.0
    y = (lt[lane, L_Y] + along * 0.0) + 0.0 * 1.0
    f[b, i, X], f[b, i, Y], f[b, i, HEADING] = x, y, 0.0
    k[b, i, LANE] = closest_lane(x, y, 0.0, lt)


@jit
def draw_corridor(
    f,
    k,
    count,
    ego,
    words,
    pos,
    has32,
    u32,
    envs,
    lt,
    li,
    starts,
    ends,
    first,
    lanes,
    length,
    vehicles_count,
    behind,
    spacing,
    ego_spacing,
    initial_lane,
    exp_lanes,
    ego_vmin,
    ego_vmax,
    objects,
    route,
    errors,
) -> None:
    """CorridorEnv._make_vehicles draw for draw: the speeds, the gaps (``behind`` of the traffic before the
    ego), the ego's lane, then each car's lane and IDM exponent; the road objects after the vehicles."""
    limit0 = lt[first[0], L_LIMIT]
    speeds = np.empty(vehicles_count)
    positions = np.empty(vehicles_count)
    for b in envs:
        f[b] = 0.0
        k[b] = 0
        errors[b] = 0
        for v in range(vehicles_count):
            speeds[v] = uniform(words, pos, b, errors, 0.7, 0.8) * limit0
        s = 10.0
        for v in range(behind):
            positions[v] = s
            s += spacing * (12 + speeds[v]) * exp_lanes * uniform(words, pos, b, errors, 0.9, 1.1)
        ego_s = s
        s += ego_spacing * (12 + 25.0) * exp_lanes * uniform(words, pos, b, errors, 0.9, 1.1)
        lane, along = _lane_at(words, pos, has32, u32, b, errors, starts, ends, first, lanes, ego_s, initial_lane)
        _place(f, k, b, 0, lt, lane, along)
        f[b, 0, SPEED] = min(25.0, 0.9 * lt[lane, L_LIMIT])
        f[b, 0, VMIN], f[b, 0, VMAX] = ego_vmin, ego_vmax
        k[b, 0, TARGET_LANE] = k[b, 0, LANE]
        k[b, 0, KIND], k[b, 0, CHECKS] = EGO, 1
        ego[b] = 0
        for v in range(behind, vehicles_count):
            positions[v] = s
            s += spacing * (12 + speeds[v]) * exp_lanes * uniform(words, pos, b, errors, 0.9, 1.1)
        i = 1
        for v in range(vehicles_count):
            if positions[v] >= length - 20:
                continue
            lane, along = _lane_at(words, pos, has32, u32, b, errors, starts, ends, first, lanes, positions[v], -1)
            _place(f, k, b, i, lt, lane, along)
            limit = lt[lane, L_LIMIT]
            f[b, i, SPEED] = min(speeds[v], limit)
            f[b, i, TARGET_SPEED] = limit
            k[b, i, TARGET_LANE] = lane
            f[b, i, TIMER] = ((f[b, i, X] + f[b, i, Y]) * PI) % LANE_CHANGE_DELAY
            f[b, i, DELTA] = uniform(words, pos, b, errors, DELTA_LOW, DELTA_HIGH)  # randomize_behavior
            f[b, i, VMIN], f[b, i, VMAX] = CORRIDOR_MIN_SPEED, MAX_SPEED
            k[b, i, KIND], k[b, i, CHECKS] = IDM, 0
            i += 1
        for o in range(objects.shape[0]):
            f[b, i + o, X], f[b, i + o, Y] = objects[o, 0], objects[o, 1]
            k[b, i + o, LANE] = np.int64(objects[o, 2])
            k[b, i + o, KIND], k[b, i + o, CHECKS] = OBSTACLE, 1
        count[b] = i + objects.shape[0]
        route[b, SEGMENT], route[b, LAST_LANE] = li[k[b, 0, LANE], L_SEGMENT], li[k[b, 0, LANE], L_INDEX]
        route[b, MISSED] = route[b, COMPLETED] = 0
