"""What the ego sees and earns: the Kinematics observation (``KinematicObservation.observe``, road objects
included), the ``lane_gaps`` observation extra (:mod:`navtactic.highway.extras`) and the tactical reward's
terms, with the corridor's route bookkeeping."""

from __future__ import annotations

import numpy as np

from navtactic.highway.sim.drivers import _neighbours
from navtactic.highway.sim.exact import clamp, wrap_to_pi
from navtactic.highway.sim.layout import (
    COMPLETED,
    CRASHED,
    END_MARGIN,
    HEADING,
    KIND,
    L_COUNT,
    L_FIRST,
    L_INDEX,
    L_LIMIT,
    L_SEGMENT,
    L_X,
    L_Y,
    LANE,
    LAST_LANE,
    LENGTH,
    MISSED,
    OBJECT_LENGTH,
    OBSTACLE,
    PERCEPTION_DISTANCE,
    SEGMENT,
    SPEED,
    X,
    Y,
    jit,
)
from navtactic.highway.sim.road import lane_distance, on_lane

FEATURES = (
    "presence",
    "x",
    "y",
    "vx",
    "vy",
    "heading",
    "cos_h",
    "sin_h",
    "cos_d",
    "sin_d",
    "long_off",
    "lat_off",
    "ang_off",
)
"""The Kinematics features the simulator computes (``Vehicle.to_dict``), in this column order."""


@jit
def _row(f, k, b, v, lt, out):
    """Vehicle.to_dict of vehicle v in FEATURES' order."""
    h, speed = f[b, v, HEADING], f[b, v, SPEED]
    c, s = np.cos(h), np.sin(h)
    out[0] = 1.0
    out[1] = f[b, v, X]
    out[2] = f[b, v, Y]
    out[3] = speed * c
    out[4] = speed * s
    out[5] = h
    if k[b, v, KIND] == OBSTACLE:  # RoadObject.to_dict: no velocity, no heading (NaN in the observation)
        out[3] = out[4] = 0.0
        out[5] = np.nan
    out[6] = c
    out[7] = s
    out[8] = 0.0
    out[9] = 0.0
    out[10] = f[b, v, X] - lt[k[b, v, LANE], L_X]
    out[11] = f[b, v, Y] - lt[k[b, v, LANE], L_Y]
    out[12] = wrap_to_pi(h - 0.0)


@jit
def kinematics(f, k, count, ego, lt, rows, columns, scaled, low, high, clip, see_behind, out) -> None:
    """The Kinematics observation of every environment's ego into ``out`` (B, rows, len(columns))."""
    full = np.empty(len(FEATURES))
    origin = np.empty(len(FEATURES))
    keys = np.empty(count.max() if count.size else 0)
    order = np.empty(count.max() if count.size else 0, dtype=np.int64)
    for b in range(f.shape[0]):
        n, e = count[b], ego[b]
        out[b] = 0.0
        _row(f, k, b, e, lt, origin)
        for c in range(len(columns)):
            out[b, 0, c] = origin[columns[c]]
        m = 0
        for v in range(n):  # close_objects_to: within the perception distance, then sorted (stable)
            if v == e:
                continue
            dx, dy = f[b, v, X] - f[b, e, X], f[b, v, Y] - f[b, e, Y]
            if not np.sqrt(dx * dx + dy * dy) < PERCEPTION_DISTANCE:
                continue
            along = lane_distance(f, k, b, e, v, lt)
            if (not see_behind or k[b, v, KIND] == OBSTACLE) and not -2 * LENGTH < along:
                continue
            key = abs(along)
            p = m
            while p > 0 and keys[p - 1] > key:
                keys[p], order[p] = keys[p - 1], order[p - 1]
                p -= 1
            keys[p], order[p] = key, v
            m += 1
        for r in range(min(m, rows - 1)):
            _row(f, k, b, order[r], lt, full)
            for q in range(1, 5):
                full[q] -= origin[q]
            for c in range(len(columns)):
                out[b, r + 1, c] = full[columns[c]]
        for r in range(min(m, rows - 1) + 1):
            for c in range(len(columns)):
                if scaled[c]:
                    value = -1 + (out[b, r, c] - low[c]) * (1 - -1) / (high[c] - low[c])
                    out[b, r, c] = clamp(value, -1.0, 1.0) if clip else value


@jit
def _gap_figures(gap, closing, scale, least):
    """navtactic.highway.extras.gap_figures: a neighbour's gap and closing rate as the observation holds them."""
    return min(max(gap / scale, -1.0), 1.0), min(max(closing / max(gap, least), -1.0), 1.0)


@jit
def lane_gaps(f, k, count, ego, lt, li, scale, least, out) -> None:
    """The ``lane_gaps`` rows of every environment's ego into ``out`` (B, 3, width): per lane (left, own,
    right) whether the ego's road has it and the gap and closing rate to the nearest vehicle ahead and behind
    in it (``Road.neighbour_vehicles``, as IDM and MOBIL search), as :func:`navtactic.highway.extras.lane_gap_rows`
    computes them; ``scale`` and ``least`` are its GAP_SCALE and MIN_GAP."""
    for b in range(f.shape[0]):
        e = ego[b]
        lane = k[b, e, LANE]
        index, first, lanes = li[lane, L_INDEX], li[lane, L_FIRST], li[lane, L_COUNT]
        for r in range(3):
            out[b, r, :] = 0.0
            j = index - 1 + r
            if j < 0 or j > lanes - 1:
                continue
            front, rear = _neighbours(f, k, b, count[b], e, first + j, lt, li)
            out[b, r, 0] = 1.0
            out[b, r, 1], out[b, r, 3] = 1.0, 1.0
            if front >= 0:
                length = OBJECT_LENGTH if k[b, front, KIND] == OBSTACLE else LENGTH
                gap = lane_distance(f, k, b, e, front, lt) - (LENGTH + length) / 2
                out[b, r, 1], out[b, r, 2] = _gap_figures(gap, f[b, e, SPEED] - f[b, front, SPEED], scale, least)
            if rear >= 0:
                length = OBJECT_LENGTH if k[b, rear, KIND] == OBSTACLE else LENGTH
                gap = -lane_distance(f, k, b, e, rear, lt) - (LENGTH + length) / 2
                out[b, r, 3], out[b, r, 4] = _gap_figures(gap, f[b, rear, SPEED] - f[b, e, SPEED], scale, least)


@jit
def tactical(
    f,
    k,
    ego,
    lt,
    li,
    active,
    dt,
    duration,
    rewards,
    forward,
    crashed,
    offroad,
    corridor,
    route,
    continues,
    length,
    progress_share,
    floor,
    weights,
) -> None:
    """TacticalReward's terms for every active environment's ego; on the corridor first CorridorEnv.step's
    route bookkeeping (``route``, with ``continues[segment, index]``: that lane goes on to the next
    segment) and its share of the route driven into ``progress_share``; ``floor`` is the scenario's
    ``progress_floor`` and ``weights`` its reward's weights (progress, collision cost, off-road cost:
    :func:`navtactic.highway.reward.reward_weights`)."""
    for b in range(f.shape[0]):
        if not active[b]:
            continue
        e = ego[b]
        lane = k[b, e, LANE]
        if corridor:
            segment = li[lane, L_SEGMENT]
            if segment > route[b, SEGMENT]:
                last = route[b, LAST_LANE]
                if not (last < continues.shape[1] and continues[route[b, SEGMENT], last]):
                    route[b, MISSED] = 1
                route[b, SEGMENT] = segment
            route[b, LAST_LANE] = li[lane, L_INDEX]
            if f[b, e, X] >= length - END_MARGIN:
                route[b, COMPLETED] = not route[b, MISSED]
            progress_share[b] = min(f[b, e, X], length) / length
        speed, h = f[b, e, SPEED], f[b, e, HEADING]
        forward[b] = speed * np.cos(h) * 1.0 + speed * np.sin(h) * 0.0
        on, _ = on_lane(f, b, e, lt, lane, 0.0)
        crashed[b] = k[b, e, CRASHED] != 0
        offroad[b] = not on and not (corridor and route[b, COMPLETED])
        limit = lt[lane, L_LIMIT]
        progress = clamp((forward[b] - floor * limit) / ((1.0 - floor) * limit), -1.0, 1.0) * dt / duration
        rewards[b, 0] = progress * weights[0]
        rewards[b, 1] = -weights[1] if crashed[b] else 0.0
        rewards[b, 2] = -weights[2] if offroad[b] and not crashed[b] else 0.0
