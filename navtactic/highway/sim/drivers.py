"""The drivers in the kernels: highway-env's IDM and MOBIL (``IDMVehicle``), the corridor's mandatory merge and
creep (navtactic's ``CorridorVehicle``), ``ControlledVehicle``'s steering control, the ego under
meta-actions (``MDPVehicle``), and IDM+MOBIL deciding for the ego (navtactic's ``IDMDriver``, the residual
mode's base)."""

from __future__ import annotations

import numpy as np

from navtactic.highway.sim.exact import arcsin, arctan, clamp, not_zero, np_power, power, tan, wrap_to_pi
from navtactic.highway.sim.layout import (
    ACC,
    ACC_MAX,
    COMFORT_ACC_MAX,
    COMFORT_ACC_MIN,
    CRASHED,
    CREEP_ROOM,
    CREEP_SPEED,
    DELTA,
    FASTER,
    HEADING,
    IDM,
    KIND,
    KP_A,
    KP_HEADING,
    KP_LATERAL,
    L_COUNT,
    L_ENDS_AT,
    L_FIRST,
    L_INDEX,
    L_LENGTH,
    L_LIMIT,
    L_SEARCH_NEXT,
    L_SEARCH_PREV,
    L_SEGMENT,
    L_WIDTH,
    L_X,
    L_Y,
    LANE,
    LANE_CHANGE_DELAY,
    LANE_CHANGE_MAX_BRAKING_IMPOSED,
    LANE_LEFT,
    LANE_RIGHT,
    LENGTH,
    MAX_STEERING_ANGLE,
    MDP,
    MERGE_LOOKAHEAD,
    MERGE_MAX_BRAKING_IMPOSED,
    OBSTACLE,
    P_DISTANCE_WANTED,
    P_MIN_GAIN,
    P_POLITENESS,
    P_TARGET_SHARE,
    P_TIME_WANTED,
    PI,
    SLOWER,
    SPEED,
    STEER,
    TARGET_LANE,
    TARGET_SPEED,
    TIMER,
    VEHICLE_LENGTH,
    X,
    Y,
    inline,
    jit,
)
from navtactic.highway.sim.road import follow_road, lane_distance, on_lane, reachable

# --- IDM and MOBIL (highway_env.vehicle.behavior.IDMVehicle) ---------------------------------------------


@inline
def _neighbours(f, k, b, n, i, lane, lt, li):
    """Road.neighbour_vehicles(vehicle i, lane): the nearest vehicle ahead (s <= s_v, the last of equals)
    and behind (s_v < s, the first of equals) among those on the lane with a 1 m margin, or (with
    connected lanes) on the lane's next or previous lane, measured from the lane's start."""
    x0, y0 = lt[lane, L_X], lt[lane, L_Y]
    half, high = lt[lane, L_WIDTH] / 2 + 1, lt[lane, L_LENGTH] + VEHICLE_LENGTH
    s = f[b, i, X] - x0
    front, rear = -1, -1
    s_front, s_rear = 0.0, 0.0
    after, before = li[lane, L_SEARCH_NEXT], li[lane, L_SEARCH_PREV]
    if after < 0 and before < 0:
        for v in range(n):
            if v == i:
                continue
            s_v = f[b, v, X] - x0
            if not (abs(f[b, v, Y] - y0) <= half and -VEHICLE_LENGTH <= s_v < high):
                continue
            if s <= s_v and (front < 0 or s_v <= s_front):
                front, s_front = v, s_v
            if s_v < s and (rear < 0 or s_v > s_rear):
                rear, s_rear = v, s_v
        return front, rear
    for v in range(n):
        if v == i:
            continue
        s_v = f[b, v, X] - x0
        on = abs(f[b, v, Y] - y0) <= half and -VEHICLE_LENGTH <= s_v < high
        if not on and after >= 0:
            on, s_v = on_lane(f, b, v, lt, after, 1.0)
            s_v += lt[lane, L_LENGTH]
        if not on and before >= 0:
            on, s_v = on_lane(f, b, v, lt, before, 1.0)
            s_v += -lt[before, L_LENGTH]
        if not on:
            continue
        if s <= s_v and (front < 0 or s_v <= s_front):
            front, s_front = v, s_v
        if s_v < s and (rear < 0 or s_v > s_rear):
            rear, s_rear = v, s_v
    return front, rear


@inline
def _desired_gap(f, b, j, k_, p):
    """IDMVehicle.desired_gap(ego j, front k_) with the deciding vehicle's parameters ``p`` (a row of
    :data:`~navtactic.highway.sim.layout.NP` values: its TIME_WANTED, DISTANCE_WANTED, ...), velocities projected
    on j's direction."""
    cj, sj = np.cos(f[b, j, HEADING]), np.sin(f[b, j, HEADING])
    ck, sk = np.cos(f[b, k_, HEADING]), np.sin(f[b, k_, HEADING])
    vj, vk = f[b, j, SPEED], f[b, k_, SPEED]
    dv = (vj * cj - vk * ck) * cj + (vj * sj - vk * sk) * sj
    ab = -COMFORT_ACC_MAX * COMFORT_ACC_MIN
    return p[P_DISTANCE_WANTED] + vj * p[P_TIME_WANTED] + vj * dv / (2 * np.sqrt(ab))


@inline
def _acceleration(f, k, b, i, j, front, lt, exact, p):
    """IDMVehicle.acceleration as vehicle i computes it (its DELTA, its parameters ``p``) for vehicle j behind
    ``front`` (-1: None)."""
    if j < 0:
        return 0.0
    kind = k[b, j, KIND]
    if kind == OBSTACLE:  # a road object is no Vehicle
        return 0.0
    controlled = kind == IDM or kind == MDP
    target = f[b, j, TARGET_SPEED] if controlled else 0.0  # a plain Vehicle has no target speed
    target = clamp(target, 0.0, lt[k[b, j, LANE], L_LIMIT])
    acceleration = COMFORT_ACC_MAX * (
        1 - power(max(f[b, j, SPEED], 0.0) / abs(not_zero(target)), f[b, i, DELTA], exact)
    )
    if front >= 0:
        d = lane_distance(f, k, b, j, front, lt)
        ratio = _desired_gap(f, b, j, front, p) / not_zero(d)
        acceleration -= COMFORT_ACC_MAX * (np_power(ratio, 2.0) if exact else np.power(ratio, 2))
    return acceleration


@jit
def _mobil(f, k, b, n, i, lane, lt, li, exact, p):
    new_preceding, new_following = _neighbours(f, k, b, n, i, lane, lt, li)
    new_following_a = _acceleration(f, k, b, i, new_following, new_preceding, lt, exact, p)
    new_following_pred_a = _acceleration(f, k, b, i, new_following, i, lt, exact, p)
    if new_following_pred_a < -LANE_CHANGE_MAX_BRAKING_IMPOSED:
        return False
    old_preceding, old_following = _neighbours(f, k, b, n, i, k[b, i, LANE], lt, li)
    self_pred_a = _acceleration(f, k, b, i, i, new_preceding, lt, exact, p)
    self_a = _acceleration(f, k, b, i, i, old_preceding, lt, exact, p)
    old_following_a = _acceleration(f, k, b, i, old_following, i, lt, exact, p)
    old_following_pred_a = _acceleration(f, k, b, i, old_following, old_preceding, lt, exact, p)
    jerk = (
        self_pred_a
        - self_a
        + p[P_POLITENESS] * (new_following_pred_a - new_following_a + old_following_pred_a - old_following_a)
    )
    return not jerk < p[P_MIN_GAIN]


@inline
def _merge_policy(f, k, b, n, i, lt, li, exact, p):
    """CorridorVehicle.change_lane_policy within MERGE_LOOKAHEAD of its lane's end: one lane towards the
    nearest lane of its road that goes on further, if that is safe for the new follower and for itself."""
    if not LANE_CHANGE_DELAY < f[b, i, TIMER]:
        return
    f[b, i, TIMER] = 0.0
    lane = k[b, i, LANE]
    end = lt[lane, L_ENDS_AT]
    here, first, lanes = li[lane, L_INDEX], li[lane, L_FIRST], li[lane, L_COUNT]
    goal = -1
    for g in range(lanes):  # min(goals, key=(abs(i - here), i))
        if lt[first + g, L_ENDS_AT] > end and (goal < 0 or abs(g - here) < abs(goal - here)):
            goal = g
    if goal < 0:
        return
    side = first + here + (1 if goal > here else -1)
    limit = LANE_CHANGE_MAX_BRAKING_IMPOSED if abs(f[b, i, SPEED]) >= 1 else MERGE_MAX_BRAKING_IMPOSED
    preceding, following = _neighbours(f, k, b, n, i, side, lt, li)
    if following >= 0 and _acceleration(f, k, b, i, following, i, lt, exact, p) < -limit:
        return
    if preceding >= 0 and (
        lane_distance(f, k, b, i, preceding, lt) < LENGTH
        or _acceleration(f, k, b, i, i, preceding, lt, exact, p) < -limit
    ):
        return
    k[b, i, TARGET_LANE] = side


@inline
def _change_lane_policy(f, k, b, n, i, lt, li, corridor, exact, route_lanes, p):
    """CorridorVehicle.change_lane_policy (``route_lanes``: its ``route_lanes``, the ego's IDM+MOBIL)."""
    lane, target = k[b, i, LANE], k[b, i, TARGET_LANE]
    end = lt[lane, L_ENDS_AT]
    lookahead = np.inf if route_lanes else MERGE_LOOKAHEAD
    if corridor and lane == target and end < np.inf and end - f[b, i, X] <= lookahead:
        _merge_policy(f, k, b, n, i, lt, li, exact, p)
        return
    if lane != target:
        if li[lane, L_SEGMENT] != li[target, L_SEGMENT]:  # on another road than its target: no abort
            return
        for v in range(n):
            if (
                v != i
                and k[b, v, LANE] != target
                and (k[b, v, KIND] == IDM or k[b, v, KIND] == MDP)
                and k[b, v, TARGET_LANE] == target
            ):
                d = lane_distance(f, k, b, i, v, lt)
                d_star = _desired_gap(f, b, i, v, p)
                if 0 < d < d_star:
                    k[b, i, TARGET_LANE] = lane
                    break
        return
    if not LANE_CHANGE_DELAY < f[b, i, TIMER]:
        return
    f[b, i, TIMER] = 0.0
    index, first, lanes = li[lane, L_INDEX], li[lane, L_FIRST], li[lane, L_COUNT]
    for side in range(2):  # RoadNetwork.side_lanes: the lane to the left, then to the right
        candidate = index - 1 if side == 0 else index + 1
        if candidate < 0 or candidate > lanes - 1:
            continue
        candidate += first
        if not reachable(f, b, i, candidate, lt, li):
            continue
        if abs(f[b, i, SPEED]) < 1:
            continue
        if route_lanes and lt[candidate, L_ENDS_AT] < lt[lane, L_ENDS_AT]:  # CorridorVehicle.mobil
            continue
        if _mobil(f, k, b, n, i, candidate, lt, li, exact, p):
            k[b, i, TARGET_LANE] = candidate


@inline
def _steering_control(f, b, i, target_lane, lt, exact):
    """ControlledVehicle.steering_control towards the centre of ``target_lane`` (heading 0 everywhere)."""
    lateral = f[b, i, Y] - lt[target_lane, L_Y]
    speed = f[b, i, SPEED]
    lateral_speed_command = -KP_LATERAL * lateral
    heading_command = arcsin(clamp(lateral_speed_command / not_zero(speed), -1.0, 1.0), exact)
    heading_ref = 0.0 + clamp(heading_command, -PI / 4, PI / 4)
    heading_rate_command = KP_HEADING * wrap_to_pi(heading_ref - f[b, i, HEADING])
    slip_angle = arcsin(clamp(LENGTH / 2 / not_zero(speed) * heading_rate_command, -1.0, 1.0), exact)
    steering_angle = arctan(2 * tan(slip_angle, exact), exact)
    return clamp(steering_angle, -MAX_STEERING_ANGLE, MAX_STEERING_ANGLE)


@jit
def _creep(f, k, b, n, i, lt, li, exact, p):
    """CorridorVehicle.act's addition: a car nearly stopped while it changes out of a lane that ends
    creeps forward while its lane has room ahead and the target lane lets it."""
    lane, target, speed = k[b, i, LANE], k[b, i, TARGET_LANE], f[b, i, SPEED]
    ahead = lt[lane, L_ENDS_AT] - f[b, i, X]
    if ahead > MERGE_LOOKAHEAD:
        return
    front, _ = _neighbours(f, k, b, n, i, lane, lt, li)
    room = lane_distance(f, k, b, i, front, lt) if front >= 0 else ahead
    if room - LENGTH < CREEP_ROOM:
        return
    front, _ = _neighbours(f, k, b, n, i, target, lt, li)
    acceleration = _acceleration(f, k, b, i, i, front, lt, exact, p)
    f[b, i, ACC] = max(f[b, i, ACC], min(acceleration, CREEP_SPEED - speed))


@jit
def idm_act(f, k, b, n, i, lt, li, corridor, exact, errors, route_lanes, p) -> None:
    """IDMVehicle.act (CorridorVehicle's on a road with lanes that end) with the parameters ``p`` (a row of the
    simulator's ``idm_params``: the traffic's, or the ego's IDM+MOBIL's); ``route_lanes``: the car keeps to its
    route's lanes (the ego's IDM+MOBIL in the corridor)."""
    if k[b, i, CRASHED]:
        return
    follow_road(f, k, b, i, lt, li, errors, route_lanes)
    _change_lane_policy(f, k, b, n, i, lt, li, corridor, exact, route_lanes, p)
    steering = clamp(
        _steering_control(f, b, i, k[b, i, TARGET_LANE], lt, exact), -MAX_STEERING_ANGLE, MAX_STEERING_ANGLE
    )
    front, _ = _neighbours(f, k, b, n, i, k[b, i, LANE], lt, li)
    acceleration = _acceleration(f, k, b, i, i, front, lt, exact, p)
    if k[b, i, LANE] != k[b, i, TARGET_LANE]:
        front, _ = _neighbours(f, k, b, n, i, k[b, i, TARGET_LANE], lt, li)
        target_acceleration = _acceleration(f, k, b, i, i, front, lt, exact, p)
        if target_acceleration < acceleration:
            acceleration = target_acceleration
    f[b, i, STEER] = steering
    f[b, i, ACC] = clamp(acceleration, -ACC_MAX, ACC_MAX)
    if corridor and k[b, i, LANE] != k[b, i, TARGET_LANE] and f[b, i, SPEED] < CREEP_SPEED:
        _creep(f, k, b, n, i, lt, li, exact, p)


# --- the ego under meta-actions (highway_env.vehicle.controller.MDPVehicle) ----------------------------------


@inline
def _speed_to_index(speed, speeds):
    x = (speed - speeds[0]) / (speeds[-1] - speeds[0])
    return int(clamp(np.rint(x * (speeds.size - 1)), 0, speeds.size - 1))


@jit
def meta_act(f, k, b, i, code, speeds, lt, li) -> None:
    """MDPVehicle.act(meta-action): a new target speed from the current speed, or a new target lane."""
    if code == FASTER or code == SLOWER:
        index = _speed_to_index(f[b, i, SPEED], speeds) + (1 if code == FASTER else -1)
        f[b, i, TARGET_SPEED] = speeds[min(max(index, 0), speeds.size - 1)]
    elif code == LANE_LEFT or code == LANE_RIGHT:
        target = k[b, i, TARGET_LANE]
        index = min(max(li[target, L_INDEX] + (1 if code == LANE_RIGHT else -1), 0), li[target, L_COUNT] - 1)
        lane = li[target, L_FIRST] + index
        if reachable(f, b, i, lane, lt, li):
            k[b, i, TARGET_LANE] = lane


@jit
def mdp_act(f, k, b, i, lt, li, exact, errors) -> None:
    """ControlledVehicle.act(): follow the target lane's centre at the target speed."""
    follow_road(f, k, b, i, lt, li, errors, False)
    f[b, i, STEER] = clamp(
        _steering_control(f, b, i, k[b, i, TARGET_LANE], lt, exact), -MAX_STEERING_ANGLE, MAX_STEERING_ANGLE
    )
    f[b, i, ACC] = KP_A * (f[b, i, TARGET_SPEED] - f[b, i, SPEED])


# --- IDM+MOBIL deciding for the ego (navtactic.highway.drivers.IDMDriver) ------------------------------------


@jit
def _ego_idm(f, k, b, n, e, lt, li, corridor, exact, errors, last_lane, steered, period, p) -> None:
    """IDMDriver.command for ego e: its shadow IDMVehicle (the ego's slot seen as traffic, its target lane and
    lane-change timer kept in the slot) decides in the ego's place; after a decision whose correction
    ``steered``, a lane the ego reached (not the target, on the same road as its lane at the last decision)
    becomes the target. ``p``: its parameters (the ego's row of ``idm_params``), its target speed that share of
    the lane's speed limit."""
    lane, last = k[b, e, LANE], last_lane[b]
    if (
        steered[b]
        and last >= 0
        and lane != last
        and li[lane, L_SEGMENT] == li[last, L_SEGMENT]
        and lane != k[b, e, TARGET_LANE]
    ):
        k[b, e, TARGET_LANE] = lane
    last_lane[b] = lane
    kind, crashed = k[b, e, KIND], k[b, e, CRASHED]
    k[b, e, KIND], k[b, e, CRASHED] = IDM, 0
    f[b, e, TARGET_SPEED] = lt[lane, L_LIMIT] * p[P_TARGET_SHARE]
    idm_act(f, k, b, n, e, lt, li, corridor, exact, errors, corridor, p)
    k[b, e, KIND], k[b, e, CRASHED] = kind, crashed
    f[b, e, TIMER] += period


@jit
def idm_commands(f, k, count, ego, lt, li, corridor, active, errors, last_lane, steered, period, params, out) -> None:
    """IDM+MOBIL's command for each active environment's ego, (acceleration [m/s²], steering [rad]) into ``out``;
    ``period`` is a decision's length [s], by which the shadow's lane-change timer runs on; ``params`` is the
    simulator's ``idm_params`` (its row 1 the ego's IDM+MOBIL's)."""
    for b in range(f.shape[0]):
        if not active[b]:
            continue
        e = ego[b]
        _ego_idm(f, k, b, count[b], e, lt, li, corridor, corridor, errors, last_lane, steered, period, params[1])
        out[b, 0], out[b, 1] = f[b, e, ACC], f[b, e, STEER]
