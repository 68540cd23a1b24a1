"""The kernels' physics: highway-env's kinematic bicycle model (``Vehicle.step``), its collisions
(``RoadObject.handle_collisions`` for the pairs ``Road.step`` checks) and ``AbstractEnv._simulate``'s
frames of acting and stepping."""

from __future__ import annotations

import numpy as np

from navtactic.highway.sim.drivers import idm_act, mdp_act, meta_act
from navtactic.highway.sim.exact import arctan, tan
from navtactic.highway.sim.layout import (
    ACC,
    CHECKS,
    CRASHED,
    DIAGONAL,
    EGO,
    HAS_IMPACT,
    HEADING,
    IDM,
    IMPACT_X,
    IMPACT_Y,
    KIND,
    LANE,
    LENGTH,
    MDP,
    OBJECT_DIAGONAL,
    OBJECT_LENGTH,
    OBJECT_WIDTH,
    OBSTACLE,
    SPEED,
    STEER,
    TIMER,
    VMAX,
    VMIN,
    WIDTH,
    X,
    Y,
    inline,
    jit,
)
from navtactic.highway.sim.road import closest_lane, follow_road


@inline
def _vehicle_step(f, k, b, i, dt, lt, exact):
    if k[b, i, KIND] == IDM:
        f[b, i, TIMER] += dt
    speed = f[b, i, SPEED]
    if k[b, i, CRASHED]:
        f[b, i, STEER] = 0.0
        f[b, i, ACC] = -1.0 * speed
    if speed > f[b, i, VMAX]:
        limit = 1.0 * (f[b, i, VMAX] - speed)
        if limit < f[b, i, ACC]:
            f[b, i, ACC] = limit
    elif speed < f[b, i, VMIN]:
        limit = 1.0 * (f[b, i, VMIN] - speed)
        if limit > f[b, i, ACC]:
            f[b, i, ACC] = limit
    heading = f[b, i, HEADING]
    beta = arctan(1 / 2 * tan(f[b, i, STEER], exact), exact)
    f[b, i, X] += speed * np.cos(heading + beta) * dt
    f[b, i, Y] += speed * np.sin(heading + beta) * dt
    if k[b, i, HAS_IMPACT]:
        f[b, i, X] += f[b, i, IMPACT_X]
        f[b, i, Y] += f[b, i, IMPACT_Y]
        k[b, i, CRASHED] = 1
        k[b, i, HAS_IMPACT] = 0
    f[b, i, HEADING] = heading + speed * np.sin(beta) / (LENGTH / 2) * dt
    f[b, i, SPEED] = speed + f[b, i, ACC] * dt
    if k[b, i, KIND] == EGO and f[b, i, SPEED] < f[b, i, VMIN]:  # navtactic's ForwardVehicle: no reversing
        f[b, i, SPEED] = f[b, i, VMIN]
    k[b, i, LANE] = closest_lane(f[b, i, X], f[b, i, Y], f[b, i, HEADING], lt)


@jit
def _polygon(f, k, b, i, out):
    """RoadObject.polygon: the rectangle's corners (closed: the first again at the end)."""
    c, s = np.cos(f[b, i, HEADING]), np.sin(f[b, i, HEADING])
    length, width = (OBJECT_LENGTH, OBJECT_WIDTH) if k[b, i, KIND] == OBSTACLE else (LENGTH, WIDTH)
    for p in range(4):
        px = -length / 2 if p < 2 else length / 2
        py = -width / 2 if p == 0 or p == 3 else width / 2
        out[p, 0] = c * px + -s * py + f[b, i, X]
        out[p, 1] = s * px + c * py + f[b, i, Y]
    out[4, 0], out[4, 1] = out[0, 0], out[0, 1]


@jit
def _project(polygon, ax, ay):
    low = high = polygon[0, 0] * ax + polygon[0, 1] * ay
    for p in range(1, 5):
        projected = polygon[p, 0] * ax + polygon[p, 1] * ay
        if projected < low:
            low = projected
        if projected > high:
            high = projected
    return low, high


@jit
def _interval_distance(min_a, max_a, min_b, max_b):
    return min_b - max_a if min_a < min_b else min_a - max_b


@jit
def _polygons_intersecting(a, b_, dax, day, dbx, dby):
    """utils.are_polygons_intersecting: (intersecting, will intersect, translation x, translation y)."""
    intersecting = will_intersect = True
    min_distance = np.inf
    tax, tay = 0.0, 0.0
    cax = (((a[0, 0] + a[1, 0]) + a[2, 0]) + a[3, 0]) / 4
    cay = (((a[0, 1] + a[1, 1]) + a[2, 1]) + a[3, 1]) / 4
    cbx = (((b_[0, 0] + b_[1, 0]) + b_[2, 0]) + b_[3, 0]) / 4
    cby = (((b_[0, 1] + b_[1, 1]) + b_[2, 1]) + b_[3, 1]) / 4
    for which in range(2):
        polygon = a if which == 0 else b_
        for e in range(4):
            nx = -polygon[e + 1, 1] + polygon[e, 1]
            ny = polygon[e + 1, 0] - polygon[e, 0]
            norm = np.sqrt(nx * nx + ny * ny)
            nx, ny = nx / norm, ny / norm
            min_a, max_a = _project(a, nx, ny)
            min_b, max_b = _project(b_, nx, ny)
            if _interval_distance(min_a, max_a, min_b, max_b) > 0:
                intersecting = False
            velocity_projection = nx * (dax - dbx) + ny * (day - dby)
            if velocity_projection < 0:
                min_a += velocity_projection
            else:
                max_a += velocity_projection
            distance = _interval_distance(min_a, max_a, min_b, max_b)
            if distance > 0:
                will_intersect = False
            if not intersecting and not will_intersect:
                break
            if abs(distance) < min_distance:
                min_distance = abs(distance)
                if (cax - cbx) * nx + (cay - cby) * ny > 0:
                    tax, tay = nx, ny
                else:
                    tax, tay = -nx, -ny
    return intersecting, will_intersect, min_distance * tax, min_distance * tay


@jit
def _handle_collisions(f, k, b, i, j, dt, pa, pb):
    """RoadObject.handle_collisions of i with j, past its checks of who checks and of the distance (in
    :func:`simulate`)."""
    _polygon(f, k, b, i, pa)
    _polygon(f, k, b, j, pb)
    si, sj = f[b, i, SPEED], f[b, j, SPEED]
    intersecting, will_intersect, tx, ty = _polygons_intersecting(
        pa,
        pb,
        si * np.cos(f[b, i, HEADING]) * dt,
        si * np.sin(f[b, i, HEADING]) * dt,
        sj * np.cos(f[b, j, HEADING]) * dt,
        sj * np.sin(f[b, j, HEADING]) * dt,
    )
    if will_intersect:
        if k[b, j, KIND] == OBSTACLE:  # the vehicle takes the whole push
            f[b, i, IMPACT_X], f[b, i, IMPACT_Y] = tx, ty
            k[b, i, HAS_IMPACT] = 1
        else:
            f[b, i, IMPACT_X], f[b, i, IMPACT_Y] = tx / 2, ty / 2
            f[b, j, IMPACT_X], f[b, j, IMPACT_Y] = -tx / 2, -ty / 2
            k[b, i, HAS_IMPACT] = k[b, j, HAS_IMPACT] = 1
    if intersecting:
        k[b, i, CRASHED] = k[b, j, CRASHED] = 1


@inline
def _simulate_roads(
    f, k, count, ego, actions, meta, speeds, frames, dt, lt, li, objects, corridor, exact, active, errors, idm
):
    """AbstractEnv._simulate for every active environment: the ego's action at the first frame (the
    controls ``actions``, or the meta-action ``meta`` with the target ``speeds``), then ``frames`` times
    Road.act and Road.step; the last ``objects`` slots of each road are its road objects. ``exact``
    calls numpy's own loops for tan & co (both constants in each of the two kernels below); the traffic drives
    with the parameters of ``idm``'s row 0 (the simulator's ``idm_params``)."""
    pa = np.empty((5, 2))
    pb = np.empty((5, 2))
    checkers = np.empty(f.shape[1], dtype=np.int64)
    for b in range(f.shape[0]):
        if not active[b]:
            continue
        n, e = count[b], ego[b]
        nv = n - objects
        if meta[b] >= 0:
            follow_road(f, k, b, e, lt, li, errors, False)
            meta_act(f, k, b, e, meta[b], speeds, lt, li)
        else:
            f[b, e, ACC] = actions[b, 0]
            f[b, e, STEER] = actions[b, 1]
        for _ in range(frames):
            for i in range(nv):
                if k[b, i, KIND] == IDM:  # np.bool_(False): typed bool as the ego's route_lanes is, not the
                    # literal False, so that idm_act compiles once for the traffic and for the ego (not twice)
                    idm_act(f, k, b, n, i, lt, li, corridor, exact, errors, np.bool_(False), idm[0])
                elif k[b, i, KIND] == MDP:
                    mdp_act(f, k, b, i, lt, li, exact, errors)
            for i in range(nv):
                _vehicle_step(f, k, b, i, dt, lt, exact)
            checking = 0  # the slots that check collisions, in order: the only partners of those that do not
            for j in range(n):
                if k[b, j, CHECKS]:
                    checkers[checking] = j
                    checking += 1
            for i in range(nv):  # each vehicle with the vehicles after it, then with the road objects
                checks = k[b, i, CHECKS] != 0
                first = 0
                while first < checking and checkers[first] <= i:
                    first += 1
                for q in range(i + 1 if checks else first, n if checks else checking):
                    j = q if checks else checkers[q]
                    dx, dy = f[b, j, X] - f[b, i, X], f[b, j, Y] - f[b, i, Y]
                    reach = (DIAGONAL + (OBJECT_DIAGONAL if j >= nv else DIAGONAL)) / 2  # j >= nv: an object
                    if np.sqrt(dx * dx + dy * dy) > reach + f[b, i, SPEED] * dt:
                        continue
                    _handle_collisions(f, k, b, i, j, dt, pa, pb)


@jit
def simulate(
    f, k, count, ego, actions, meta, speeds, frames, dt, lt, li, objects, corridor, active, errors, idm
) -> None:
    """:func:`_simulate_roads` for the highways (``corridor`` false: IDMVehicle traffic, numba's tan & co) and
    for the corridor (true: CorridorVehicle traffic, numpy's own tan & co). One kernel for both, the road
    kind an argument rather than a constant: it compiles in half the time of two specialised kernels
    (about 50 s against 95 s on one core, once per install), at the same speed on the highways and 2-3%
    fewer steps a second on the corridor. IDM+MOBIL (:func:`~navtactic.highway.sim.drivers.idm_act`) is a
    call rather than inlined: it is compiled once for the traffic here and for the ego's IDM+MOBIL in the
    residual mode (the whole compile 39 s instead of 63 s plus 24 s), at the same speed within the
    machine's noise (highway-fast 83-85k against 84-87k steps a second, highway 12.1-12.2k against
    9.4-10.7k)."""
    _simulate_roads(
        f, k, count, ego, actions, meta, speeds, frames, dt, lt, li, objects, corridor, corridor, active, errors, idm
    )
